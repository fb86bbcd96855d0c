#!/usr/bin/env python3
"""Independent reference ("oracle") for the trajectory-evaluation tests.

This script recomputes, with nothing but Python 3 and numpy, the numbers that
the C++ trajectory evaluation is checked against.  It is a from-scratch
re-implementation of the published algorithms of

  * evo (M. Grupp)            - timestamp association (sync.associate_trajectories),
                                Umeyama SE(3)/Sim(3) alignment, APE (translation
                                part) and RPE (translation part and rotation angle,
                                all_pairs=False, delta in frames or metres);
  * kitti-odom-eval (H. Zhan) - and the KITTI odometry devkit it follows:
                                segment errors over path lengths 100..800 m,
                                first frames every 10th frame, reported as
                                percent and deg/100 m.

No code was copied from those projects; only the algorithm descriptions were
followed.  All arithmetic is float64.

Usage:   /usr/bin/python3 tools/reference/eval_reference.py [DATA_DIR] > \
             tools/reference/eval_reference_values.txt
DATA_DIR defaults to ../shared/data relative to the repository root
(i.e. /work/shared/data in the development checkout).

All numbers are printed with repr() (shortest round-trip representation,
i.e. the full float64 value, up to 17 significant digits).
"""

import os
import sys

import numpy as np

# --------------------------------------------------------------------------
# Data loading
# --------------------------------------------------------------------------


def load_rows(path):
    """Numeric rows of a whitespace-separated text file; '#' comments and
    blank lines are skipped.  Returns a 2-D float64 array."""
    rows = []
    with open(path, "r") as f:
        for line in f:
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            rows.append([float(v) for v in line.split()])
    width = len(rows[0])
    assert all(len(r) == width for r in rows), path + ": ragged rows"
    return np.array(rows, dtype=np.float64)


def poses_from_12(m):
    """N x 12 (3x4 row-major [R|t]) -> N x 4 x 4 homogeneous poses."""
    n = m.shape[0]
    T = np.zeros((n, 4, 4))
    T[:, :3, :4] = m.reshape(n, 3, 4)
    T[:, 3, 3] = 1.0
    return T


def quat_to_rot(q_xyzw):
    """N x 4 quaternions (qx qy qz qw) -> N x 3 x 3 rotation matrices.
    Quaternions are normalised first (as evo's quaternion_matrix does)."""
    q = q_xyzw / np.linalg.norm(q_xyzw, axis=1, keepdims=True)
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    R = np.empty((q.shape[0], 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - z * w)
    R[:, 0, 2] = 2 * (x * z + y * w)
    R[:, 1, 0] = 2 * (x * y + z * w)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - x * w)
    R[:, 2, 0] = 2 * (x * z - y * w)
    R[:, 2, 1] = 2 * (y * z + x * w)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def load_kitti(path):
    """KITTI file: 12 numbers per line.  Returns N x 4 x 4."""
    m = load_rows(path)
    assert m.shape[1] == 12, path
    return poses_from_12(m)


def load_kitti_indexed(path):
    """13 columns: integer frame index, then 12 KITTI numbers.
    Returns (int indices, N x 4 x 4)."""
    m = load_rows(path)
    assert m.shape[1] == 13, path
    idx = m[:, 0].astype(np.int64)
    assert np.all(idx == m[:, 0]), path + ": non-integer frame index"
    return idx, poses_from_12(m[:, 1:])


def load_kitti_timed(path):
    """13 columns: time, then 12 KITTI numbers (RobotCar ground truth).
    Returns (times, N x 4 x 4)."""
    m = load_rows(path)
    assert m.shape[1] == 13, path
    return m[:, 0].copy(), poses_from_12(m[:, 1:])


def load_tum(path):
    """TUM file: t tx ty tz qx qy qz qw.  Returns (times, N x 4 x 4)."""
    m = load_rows(path)
    assert m.shape[1] == 8, path
    n = m.shape[0]
    T = np.zeros((n, 4, 4))
    T[:, :3, :3] = quat_to_rot(m[:, 4:8])
    T[:, :3, 3] = m[:, 1:4]
    T[:, 3, 3] = 1.0
    return m[:, 0].copy(), T


def load_times(path):
    m = load_rows(path)
    assert m.shape[1] == 1, path
    return m[:, 0].copy()


# --------------------------------------------------------------------------
# Association
# --------------------------------------------------------------------------


def associate_by_index(est_idx, n_ref):
    """Estimate pose with frame index k pairs with reference pose k (the
    0-based line number of the reference file).  Returns (ref_ids, est_ids)
    in the order of the estimate file."""
    keep = (est_idx >= 0) & (est_idx < n_ref)
    est_ids = np.nonzero(keep)[0]
    return est_idx[keep].astype(np.int64), est_ids


def associate_by_time(t_ref, t_est, max_diff=0.01):
    """evo's sync.associate_trajectories (offset 0).

    traj_1 = reference, traj_2 = estimate.  If the estimate has MORE poses
    than the reference, the estimate is the "long" trajectory and the
    reference the "short" one; otherwise (including equal sizes) the
    reference is long and the estimate short.  For each short pose, in order,
    the long pose with the smallest |t_long - t_short| is taken (first
    minimum on ties, as numpy.argmin) and kept if the difference <= max_diff.

    Returns (ref_ids, est_ids, n_duplicate_long_indices)."""
    snd_longer = len(t_est) > len(t_ref)
    t_long, t_short = (t_est, t_ref) if snd_longer else (t_ref, t_est)
    short_ids, long_ids = [], []
    for i, ts in enumerate(t_short):
        diffs = np.abs(t_long - ts)
        j = int(np.argmin(diffs))
        if diffs[j] <= max_diff:
            short_ids.append(i)
            long_ids.append(j)
    short_ids = np.array(short_ids, dtype=np.int64)
    long_ids = np.array(long_ids, dtype=np.int64)
    n_dup = len(long_ids) - len(np.unique(long_ids))
    if snd_longer:
        return short_ids, long_ids, n_dup  # ref short, est long
    return long_ids, short_ids, n_dup  # ref long, est short


# --------------------------------------------------------------------------
# Geometry helpers
# --------------------------------------------------------------------------


def inv_se3(T):
    """Inverse of (stacked) 4x4 matrices.  A general matrix inverse, as
    numpy.linalg.inv in kitti-odom-eval; the input rotations of text files
    are not exactly orthonormal, so this differs (slightly) from the
    transpose-based SE(3) inverse.  See the sensitivity block in case A."""
    return np.linalg.inv(T)


def inv_se3_transpose(T):
    """SE(3) inverse [R^T, -R^T t] (evo's lie.se3_inverse); only used for
    the sensitivity check."""
    Ti = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    Ti[..., :3, :3] = Rt
    Ti[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    Ti[..., 3, 3] = 1.0
    return Ti


def path_length(positions):
    """Cumulative distance along a sequence of positions (N x 3):
    dist[0] = 0, dist[i] = dist[i-1] + ||p_i - p_{i-1}||."""
    steps = np.sqrt(np.sum(np.diff(positions, axis=0) ** 2, axis=1))
    return np.concatenate([[0.0], np.cumsum(steps)])


def rot_angle(R):
    """Rotation angle (rad) of stacked 3x3 matrices:
    arccos(clip((trace - 1) / 2, -1, 1))."""
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    return np.arccos(np.clip(0.5 * (tr - 1.0), -1.0, 1.0))


def rot_angle_quat(R):
    """Rotation angle (rad) via the unit quaternion of each 3x3 matrix, the
    way scipy's Rotation.from_matrix(R).magnitude() gets it (evo's
    so3_log_angle): pick the largest of (R00, R11, R22, trace) to build an
    unnormalised quaternion, normalise it, angle = 2 atan2(|v|, |w|).
    Normalising makes this insensitive to the small non-orthonormality of
    rotations read from text files, unlike arccos((trace - 1) / 2).  Only
    used for the sensitivity check."""
    R = np.asarray(R).reshape(-1, 3, 3)
    out_ = np.empty(R.shape[0])
    for n, m in enumerate(R):
        tr = m[0, 0] + m[1, 1] + m[2, 2]
        dec = [m[0, 0], m[1, 1], m[2, 2], tr]
        c = int(np.argmax(dec))
        q = np.empty(4)  # x y z w
        if c == 3:
            q[0] = m[2, 1] - m[1, 2]
            q[1] = m[0, 2] - m[2, 0]
            q[2] = m[1, 0] - m[0, 1]
            q[3] = 1.0 + tr
        else:
            i, j, k = c, (c + 1) % 3, (c + 2) % 3
            q[i] = 1.0 - tr + 2.0 * m[i, i]
            q[j] = m[j, i] + m[i, j]
            q[k] = m[k, i] + m[i, k]
            q[3] = m[k, j] - m[j, k]
        q /= np.linalg.norm(q)
        out_[n] = 2.0 * np.arctan2(np.linalg.norm(q[:3]), abs(q[3]))
    return out_


# --------------------------------------------------------------------------
# Umeyama alignment
# --------------------------------------------------------------------------


def umeyama(x, y, with_scale):
    """Least-squares similarity y ~ c R x + t (Umeyama 1991).
    x, y: 3 x n.  Returns (R, t, c)."""
    n = x.shape[1]
    mean_x = x.mean(axis=1)
    mean_y = y.mean(axis=1)
    xc = x - mean_x[:, None]
    yc = y - mean_y[:, None]
    sigma_x = np.sum(xc * xc) / n
    cov = (yc @ xc.T) / n
    U, d, Vt = np.linalg.svd(cov)
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0.0:
        S[2, 2] = -1.0
    R = U @ S @ Vt
    c = np.trace(np.diag(d) @ S) / sigma_x if with_scale else 1.0
    t = mean_y - c * (R @ mean_x)
    return R, t, c


def align(est, ref, mode):
    """Align stacked estimate poses (n x 4 x 4) to reference poses.
    mode: 'none', 'se3' or 'sim3'.  p' = c R p + t, R_est' = R R_est.
    Returns (aligned poses, c, R, t)."""
    if mode == "none":
        return est.copy(), 1.0, np.eye(3), np.zeros(3)
    R, t, c = umeyama(est[:, :3, 3].T, ref[:, :3, 3].T, mode == "sim3")
    out = est.copy()
    out[:, :3, :3] = R @ est[:, :3, :3]
    out[:, :3, 3] = c * (est[:, :3, 3] @ R.T) + t
    return out, c, R, t


# --------------------------------------------------------------------------
# Metrics
# --------------------------------------------------------------------------


def stats(e):
    e = np.asarray(e, dtype=np.float64)
    return {
        "rmse": float(np.sqrt(np.mean(e * e))),
        "mean": float(np.mean(e)),
        "median": float(np.median(e)),
        "std": float(np.std(e)),
        "min": float(np.min(e)),
        "max": float(np.max(e)),
    }


def ate(ref, est_aligned):
    """evo APE, translation part: e_i = ||p_ref_i - p'_est_i||."""
    e = np.sqrt(np.sum((ref[:, :3, 3] - est_aligned[:, :3, 3]) ** 2, axis=1))
    return stats(e)


def rpe_pairs_frames(n, delta):
    ids = np.arange(0, n, delta)
    return list(zip(ids[:-1], ids[1:]))


def rpe_pairs_metres(positions, delta):
    """evo filter_pairs_by_path (all_pairs=False), walking the given
    positions; index 0 is not added."""
    ids = []
    current_path = 0.0
    prev = positions[0]
    for i in range(len(positions)):
        current_path += float(np.linalg.norm(positions[i] - prev))
        prev = positions[i]
        if current_path >= delta:
            ids.append(i)
            current_path = 0.0
    return list(zip(ids[:-1], ids[1:]))


def rpe(ref, est_aligned, pairs, inv=inv_se3, angle=rot_angle):
    """evo RPE: E = inv(inv(Q_i) Q_j) (inv(P_i) P_j); translation error
    ||E[:3,3]||, rotation error = angle of E[:3,:3] in degrees."""
    i = np.array([p[0] for p in pairs], dtype=np.int64)
    j = np.array([p[1] for p in pairs], dtype=np.int64)
    Q_rel = inv(ref[i]) @ ref[j]
    P_rel = inv(est_aligned[i]) @ est_aligned[j]
    E = inv(Q_rel) @ P_rel
    te = np.sqrt(np.sum(E[:, :3, 3] ** 2, axis=1))
    re = np.degrees(angle(E[:, :3, :3]))
    return len(pairs), stats(te), stats(re)


LENGTHS = [100, 200, 300, 400, 500, 600, 700, 800]


def kitti_segments(ref_full, ref_ids, est_aligned, inv=inv_se3, dist=None):
    """KITTI devkit / kitti-odom-eval segment errors.

    ref_full: all reference poses (the distances are taken over all of them);
    ref_ids[k]: the reference index that est_aligned[k] is associated with.
    dist may be given explicitly (used to reproduce a kitti-odom-eval quirk).
    Returns a list of (r_err/len, t_err/len, len)."""
    n_ref = ref_full.shape[0]
    if dist is None:
        dist = path_length(ref_full[:, :3, 3])
    est_of = {}
    for k, r in enumerate(ref_ids):
        est_of[int(r)] = est_aligned[k]  # with duplicates the last one wins
    errs = []
    for first in range(0, n_ref, 10):
        for L in LENGTHS:
            # first i >= first with dist[i] > dist[first] + L
            # (dist is non-decreasing, so a right-sided binary search gives
            # exactly the devkit's linear scan)
            last = int(np.searchsorted(dist, dist[first] + L, side="right"))
            if last >= n_ref:
                continue  # -1 in the devkit: sequence not long enough
            if first not in est_of or last not in est_of:
                continue
            d_gt = inv(ref_full[first]) @ ref_full[last]
            d_est = inv(est_of[first]) @ est_of[last]
            err = inv(d_est) @ d_gt
            r_err = float(rot_angle(err[:3, :3]))
            t_err = float(np.sqrt(np.sum(err[:3, 3] ** 2)))
            errs.append((r_err / L, t_err / L, L))
    return errs


# --------------------------------------------------------------------------
# Printing
# --------------------------------------------------------------------------


VALUES = {}  # label -> float, for the self-consistency comparisons


def out(label, value):
    if isinstance(value, (float, np.floating, int, np.integer)):
        VALUES[label] = float(value)
    if isinstance(value, (float, np.floating)):
        value = repr(float(value))
    elif isinstance(value, (np.integer,)):
        value = repr(int(value))
    elif isinstance(value, (list, tuple, np.ndarray)):
        value = " ".join(repr(float(v)) for v in value)
    print(f"{label} = {value}")


def print_stats(prefix, s, keys=("rmse", "mean", "median", "std", "min", "max")):
    for k in keys:
        out(f"{prefix}.{k}", s[k])


def print_rpe(prefix, ref, est_aligned, pairs, inv=inv_se3, angle=rot_angle):
    n, st, sr = rpe(ref, est_aligned, pairs, inv, angle)
    out(f"{prefix}.pairs", n)
    print_stats(f"{prefix}.trans_m", st)
    print_stats(f"{prefix}.rot_deg", sr)


def print_segments(prefix, errs):
    out(f"{prefix}.count", len(errs))
    if not errs:
        return
    a = np.array(errs)
    out(f"{prefix}.t_err_percent", np.mean(a[:, 1]) * 100.0)
    out(f"{prefix}.r_err_deg_per_100m", np.mean(a[:, 0]) * 180.0 / np.pi * 100.0)
    for L in LENGTHS:
        sel = a[a[:, 2] == L]
        if len(sel) == 0:
            continue
        out(f"{prefix}.len{L}.count", len(sel))
        out(f"{prefix}.len{L}.t_err_percent", np.mean(sel[:, 1]) * 100.0)
        out(f"{prefix}.len{L}.r_err_deg_per_100m",
            np.mean(sel[:, 0]) * 180.0 / np.pi * 100.0)


def header(title):
    print()
    print("# " + "=" * 74)
    print("# " + title)
    print("# " + "=" * 74)


# --------------------------------------------------------------------------
# Cases
# --------------------------------------------------------------------------


def case_a(D):
    header("A. evo_KITTI_00_ORB.txt vs kitti_gt/00.txt, association by index")
    ref_full = load_kitti(os.path.join(D, "kitti_gt/00.txt"))
    est_all = load_kitti(os.path.join(D, "trajectories/evo_KITTI_00_ORB.txt"))
    ref_ids, est_ids = associate_by_index(np.arange(len(est_all)), len(ref_full))
    ref, est = ref_full[ref_ids], est_all[est_ids]
    out("A.pairs", len(ref_ids))
    for mode in ("se3", "sim3"):
        p = f"A.{mode}"
        ea, c, _, _ = align(est, ref, mode)
        out(f"{p}.scale", c)
        print_stats(f"{p}.ate", ate(ref, ea))
        print_rpe(f"{p}.rpe_1frame", ref, ea, rpe_pairs_frames(len(ea), 1))
        print_rpe(f"{p}.rpe_100m", ref, ea, rpe_pairs_metres(ea[:, :3, 3], 100.0))
        print_segments(f"{p}.kitti", kitti_segments(ref_full, ref_ids, ea))

    # Sensitivity: the KITTI/ORB text files hold rotations that are only
    # orthonormal to ~1e-7, so a transpose-based SE(3) inverse (evo) and a
    # general matrix inverse (numpy.linalg.inv, kitti-odom-eval) give slightly
    # different results, most visible in small rotation angles (arccos is
    # ill-conditioned near 0).  The numbers above use the general inverse.
    print("# sensitivity: same quantities with the transpose-based SE(3) inverse")
    ea, c, _, _ = align(est, ref, "sim3")
    print_rpe("A.sim3.rpe_1frame.transpose_inv", ref, ea,
              rpe_pairs_frames(len(ea), 1), inv=inv_se3_transpose)
    print_rpe("A.sim3.rpe_100m.transpose_inv", ref, ea,
              rpe_pairs_metres(ea[:, :3, 3], 100.0), inv=inv_se3_transpose)
    print_segments("A.sim3.kitti.transpose_inv",
                   kitti_segments(ref_full, ref_ids, ea, inv=inv_se3_transpose))
    # What evo itself computes: transpose-based inverse AND the angle from
    # the normalised quaternion (scipy).  For the rotation RPE on KITTI text
    # data this differs clearly from the arccos definition used above.
    print("# sensitivity: evo-like RPE (transpose inverse + quaternion angle)")
    print_rpe("A.sim3.rpe_1frame.evo_like", ref, ea, rpe_pairs_frames(len(ea), 1),
              inv=inv_se3_transpose, angle=rot_angle_quat)
    print_rpe("A.sim3.rpe_100m.evo_like", ref, ea,
              rpe_pairs_metres(ea[:, :3, 3], 100.0),
              inv=inv_se3_transpose, angle=rot_angle_quat)


def case_b(D):
    header("B. evo_fr2_desk_ORB.txt vs evo_fr2_desk_groundtruth.txt, "
           "timestamp association max_diff 0.01")
    t_ref, ref_all = load_tum(os.path.join(D, "trajectories/evo_fr2_desk_groundtruth.txt"))
    t_est, est_all = load_tum(os.path.join(D, "trajectories/evo_fr2_desk_ORB.txt"))
    out("B.ref_poses", len(t_ref))
    out("B.est_poses", len(t_est))
    ref_ids, est_ids, n_dup = associate_by_time(t_ref, t_est, 0.01)
    out("B.pairs", len(ref_ids))
    out("B.duplicate_long_indices", n_dup)
    ref, est = ref_all[ref_ids], est_all[est_ids]
    ea, c, _, _ = align(est, ref, "se3")
    out("B.se3.scale", c)
    print_stats("B.se3.ate", ate(ref, ea))
    print_rpe("B.se3.rpe_1frame", ref, ea, rpe_pairs_frames(len(ea), 1))
    print("# sensitivity: evo-like RPE (transpose inverse + quaternion angle)")
    print_rpe("B.se3.rpe_1frame.evo_like", ref, ea, rpe_pairs_frames(len(ea), 1),
              inv=inv_se3_transpose, angle=rot_angle_quat)
    ea, c, _, _ = align(est, ref, "sim3")
    out("B.sim3.scale", c)
    print_stats("B.sim3.ate", ate(ref, ea))
    ea, c, _, _ = align(est, ref, "none")
    print_stats("B.none.ate", ate(ref, ea))


def case_c(D):
    header("C. evo_freiburg1_xyz-ORB_kf_mono.txt vs evo_freiburg1_xyz-groundtruth.txt, "
           "timestamp association max_diff 0.01")
    t_ref, ref_all = load_tum(os.path.join(D, "trajectories/evo_freiburg1_xyz-groundtruth.txt"))
    t_est, est_all = load_tum(os.path.join(D, "trajectories/evo_freiburg1_xyz-ORB_kf_mono.txt"))
    out("C.ref_poses", len(t_ref))
    out("C.est_poses", len(t_est))
    ref_ids, est_ids, n_dup = associate_by_time(t_ref, t_est, 0.01)
    out("C.pairs", len(ref_ids))
    out("C.duplicate_long_indices", n_dup)
    ref, est = ref_all[ref_ids], est_all[est_ids]
    ea, c, _, _ = align(est, ref, "sim3")
    out("C.sim3.scale", c)
    print_stats("C.sim3.ate", ate(ref, ea))
    print_rpe("C.sim3.rpe_1frame", ref, ea, rpe_pairs_frames(len(ea), 1))


def rebase(poses, T0):
    """Left-multiply all poses by inv(T0)."""
    return inv_se3(T0) @ poses


def case_kitti_indexed(D, tag, seq):
    header(f"{tag}. kittiodomeval_example0_{seq}.txt vs kitti_gt/{seq}.txt, "
           "association by frame index (column 0)")
    ref_full = load_kitti(os.path.join(D, f"kitti_gt/{seq}.txt"))
    idx, est_all = load_kitti_indexed(os.path.join(D, f"trajectories/kittiodomeval_example0_{seq}.txt"))
    ref_ids, est_ids = associate_by_index(idx, len(ref_full))
    out(f"{tag}.ref_poses", len(ref_full))
    out(f"{tag}.pairs", len(ref_ids))
    out(f"{tag}.first_index", int(ref_ids[0]))
    out(f"{tag}.last_index", int(ref_ids[-1]))
    ref, est = ref_full[ref_ids], est_all[est_ids]
    ea, c, _, _ = align(est, ref, "sim3")
    out(f"{tag}.sim3.scale", c)
    print_stats(f"{tag}.sim3.ate", ate(ref, ea))
    print_segments(f"{tag}.sim3.kitti", kitti_segments(ref_full, ref_ids, ea))
    print_rpe(f"{tag}.sim3.rpe_1frame", ref, ea, rpe_pairs_frames(len(ea), 1))

    # Verification of the claim that re-basing both trajectories by their
    # first associated pose (what kitti-odom-eval does before aligning)
    # changes none of the numbers: rebase the FULL reference by its pose at
    # the first associated index and the estimate by its first pose, then
    # redo the whole evaluation.
    print(f"# rebasing check ({tag}): everything recomputed after re-basing both "
          "trajectories by their first associated pose")
    k0 = int(ref_ids[0])
    ref_full_rb = rebase(ref_full, ref_full[k0])
    est_rb = rebase(est, est[0])
    ref_rb = ref_full_rb[ref_ids]
    ea_rb, c_rb, _, _ = align(est_rb, ref_rb, "sim3")
    out(f"{tag}.rebased.sim3.scale", c_rb)
    print_stats(f"{tag}.rebased.sim3.ate", ate(ref_rb, ea_rb))
    print_segments(f"{tag}.rebased.sim3.kitti", kitti_segments(ref_full_rb, ref_ids, ea_rb))
    print_rpe(f"{tag}.rebased.sim3.rpe_1frame", ref_rb, ea_rb,
              rpe_pairs_frames(len(ea_rb), 1))
    # Largest relative difference over all numbers (counts must be equal).
    # It is not exactly 0: the ground-truth rotations are printed with 7
    # significant digits, so inv(Q_k0) is not exactly rigid and re-basing
    # perturbs the data at the ~1e-7 level.
    worst, worst_key, count_mismatch = 0.0, "", 0
    for key, v in VALUES.items():
        if not key.startswith(f"{tag}.sim3."):
            continue
        w = VALUES[key.replace(f"{tag}.sim3.", f"{tag}.rebased.sim3.", 1)]
        if key.endswith(".count") or key.endswith(".pairs"):
            count_mismatch += int(v != w)
            continue
        if key.endswith(".min") and v == 0.0 and w == 0.0:
            continue
        rel = abs(v - w) / max(abs(v), abs(w), 1e-300)
        if rel > worst:
            worst, worst_key = rel, key
    out(f"{tag}.rebased.count_mismatches", count_mismatch)
    out(f"{tag}.rebased.max_relative_difference", worst)
    print(f"# (largest for {worst_key})")

    # kitti-odom-eval quirk: it re-bases only the reference poses whose
    # frame index also occurs in the estimate; reference frames before the
    # first estimated frame stay un-rebased, yet its path distances run over
    # ALL reference poses.  So dist[] differs from the true path length for
    # first_frame < first estimated index.  Reproduce that literally, for
    # information only (the C++ follows the consistent definition above).
    ref_quirk = ref_full.copy()
    ref_quirk[ref_ids] = ref_full_rb[ref_ids]
    dist_quirk = path_length(ref_quirk[:, :3, 3])
    dist_true = path_length(ref_full[:, :3, 3])
    out(f"{tag}.kitti_odom_eval_literal.max_abs_dist_difference_m",
        float(np.max(np.abs(dist_quirk - dist_true))))
    print_segments(f"{tag}.kitti_odom_eval_literal.sim3.kitti",
                   kitti_segments(ref_quirk, ref_ids, ea_rb, dist=dist_quirk))


def case_f(D):
    header("F. cnnsvo_kitti00_keyframes_tum.txt vs kitti_gt/00.txt with 00_times.txt, "
           "timestamp association max_diff 0.01")
    ref_full = load_kitti(os.path.join(D, "kitti_gt/00.txt"))
    t_ref = load_times(os.path.join(D, "kitti_gt/00_times.txt"))
    assert len(t_ref) == len(ref_full)
    t_est, est_all = load_tum(os.path.join(D, "trajectories/cnnsvo_kitti00_keyframes_tum.txt"))
    out("F.ref_poses", len(t_ref))
    out("F.est_poses", len(t_est))
    ref_ids, est_ids, n_dup = associate_by_time(t_ref, t_est, 0.01)
    out("F.pairs", len(ref_ids))
    out("F.duplicate_long_indices", n_dup)
    out("F.first_ref_index", int(ref_ids[0]))
    out("F.last_ref_index", int(ref_ids[-1]))
    ref, est = ref_full[ref_ids], est_all[est_ids]
    ea, c, _, _ = align(est, ref, "sim3")
    out("F.sim3.scale", c)
    print_stats("F.sim3.ate", ate(ref, ea))
    print_segments("F.sim3.kitti", kitti_segments(ref_full, ref_ids, ea))


def case_g(D):
    header("G. robotcar_gt/00.txt read as timestamped KITTI (time, then 3x4)")
    t, T = load_kitti_timed(os.path.join(D, "robotcar_gt/00.txt"))
    out("G.poses", len(t))
    out("G.first_time", t[0])
    out("G.last_time", t[-1])
    out("G.last_translation_xyz", T[-1, :3, 3])
    out("G.path_length_m", path_length(T[:, :3, 3])[-1])


def kitti00_info(D):
    header("kitti_gt/00.txt")
    T = load_kitti(os.path.join(D, "kitti_gt/00.txt"))
    out("KITTI00.poses", len(T))
    out("KITTI00.path_length_m", path_length(T[:, :3, 3])[-1])


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    default = os.path.normpath(os.path.join(here, "..", "..", "..", "shared", "data"))
    D = sys.argv[1] if len(sys.argv) > 1 else default
    print("# Reference values for the trajectory-evaluation tests.")
    print("# Generated by tools/reference/eval_reference.py (python3 + numpy "
          + np.__version__ + "); do not edit by hand.")
    print("# Conventions: ATE/RPE as evo (APE translation part; RPE all_pairs=False on")
    print("# the aligned estimate, rotation angle = arccos((tr-1)/2) in degrees);")
    print("# KITTI segments as the devkit/kitti-odom-eval (lengths 100..800 m, step 10,")
    print("# t_err in percent, r_err in deg/100 m).  4x4 inverses: numpy.linalg.inv.")
    print("# std is the population standard deviation (numpy.std, ddof=0).")
    kitti00_info(D)
    case_a(D)
    case_b(D)
    case_c(D)
    case_kitti_indexed(D, "D", "09")
    case_kitti_indexed(D, "E", "10")
    case_f(D)
    case_g(D)


if __name__ == "__main__":
    main()
