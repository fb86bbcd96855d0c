#!/usr/bin/env python3
"""Independent reference values for the depth-filter seed (test/test_mapping.cpp).

Written from the formulas of Vogiatzis & Hernandez (2011) as rpg_svo applies them
(reference section 2.11), in plain Python floats, without looking at the C++: the Gaussian x
Beta moment matching, and tau from the law of sines computed by rotating the current ray by one
pixel angle and intersecting it with the reference ray (a direct geometric construction, not
the sine formula).
"""
import math


def update(a, b, mu, sigma2, z_range, x, tau2):
    s2 = 1.0 / (1.0 / sigma2 + 1.0 / tau2)
    m = s2 * (mu / sigma2 + x / tau2)
    var = sigma2 + tau2
    gauss = math.exp(-0.5 * (x - mu) ** 2 / var) / math.sqrt(2 * math.pi * var)
    c1 = a / (a + b) * gauss
    c2 = b / (a + b) / z_range
    c1, c2 = c1 / (c1 + c2), c2 / (c1 + c2)
    f = c1 * (a + 1) / (a + b + 1) + c2 * a / (a + b + 1)
    e = (c1 * (a + 1) * (a + 2) + c2 * a * (a + 1)) / ((a + b + 1) * (a + b + 2))
    mu_new = c1 * m + c2 * mu
    sigma2_new = c1 * (s2 + m * m) + c2 * (sigma2 + mu * mu) - mu_new ** 2
    a_new = (e - f) / (f - e / f)
    b_new = a_new * (1 - f) / f
    return a_new, b_new, mu_new, sigma2_new, c1  # c1: the measurement's inlier weight


def tau_geometric(t, f, z, angle):
    """Reference camera at the origin, ray f; current camera centre at t (in the reference
    frame). The point P = f z is seen from t along P - t; that ray turned by `angle` away from
    the baseline, in the plane of f and t, meets the reference ray at z + tau."""
    p = [fi * z for fi in f]
    r = [pi - ti for pi, ti in zip(p, t)]        # current ray towards P
    # plane basis: u = unit(-t) from the current centre towards the reference centre
    tn = math.sqrt(sum(ti * ti for ti in t))
    u = [-ti / tn for ti in t]
    rn = math.sqrt(sum(ri * ri for ri in r))
    r = [ri / rn for ri in r]
    # w: unit vector in the plane, orthogonal to u, on the side of r
    dot = sum(ri * ui for ri, ui in zip(r, u))
    w = [ri - dot * ui for ri, ui in zip(r, u)]
    wn = math.sqrt(sum(wi * wi for wi in w))
    w = [wi / wn for wi in w]
    beta = math.atan2(sum(ri * wi for ri, wi in zip(r, w)), dot)
    beta += angle
    r2 = [math.cos(beta) * ui + math.sin(beta) * wi for ui, wi in zip(u, w)]
    # solve t + s r2 = l f for (s, l) by least squares (2 unknowns, 3 equations)
    A = [[r2[i], -f[i]] for i in range(3)]
    rhs = [-t[i] for i in range(3)]
    ata = [[sum(A[k][i] * A[k][j] for k in range(3)) for j in range(2)] for i in range(2)]
    atb = [sum(A[k][i] * rhs[k] for k in range(3)) for i in range(2)]
    det = ata[0][0] * ata[1][1] - ata[0][1] * ata[1][0]
    l = (ata[0][0] * atb[1] - ata[1][0] * atb[0]) / det
    return l - z


def inverse_tau_geometric(t, f, z, angle):
    """The one-pixel error in inverse depth: |1/z - 1/(z + tau)| from the same construction
    (the turned ray's intersection l = z + tau is negative where it meets the reference ray
    behind the camera; 1/l passes through 0 there, continuously)."""
    return abs(1.0 / z - 1.0 / (z + tau_geometric(t, f, z, angle)))


def inverse_tau_rpg_svo(t, f, z, angle):
    """rpg_svo's conversion of tau to inverse depth, for comparison."""
    tau = tau_geometric(t, f, z, angle)
    return 0.5 * (1.0 / max(1e-7, z - tau) - 1.0 / (z + tau))


if __name__ == "__main__":
    cases = [
        # a, b, mu, sigma2, z_range, x, tau2
        (10, 10, 1 / 10.0, (1 / 60.0) ** 2, 1 / 2.0, 1 / 10.5, 1e-5),   # inlier near the mean
        (10, 10, 1 / 10.0, (1 / 60.0) ** 2, 1 / 2.0, 1 / 3.0, 1e-5),    # far outlier
        (12.3, 8.1, 0.25, 0.004, 0.8, 0.21, 2e-4),                      # a later state
    ]
    for c in cases:
        print("update", c, "->", ["%.17g" % v for v in update(*c)])
    fx = 718.856
    angle = 2 * math.atan(1 / (2 * fx))
    for t, f, z in [((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), 10.0),
                    ((0.2, -0.05, 1.0), (0.3, 0.1, 0.948683298050514), 15.0)]:
        n = math.sqrt(sum(v * v for v in f))
        f = tuple(v / n for v in f)
        print("tau", t, f, z, "->", "%.17g" % tau_geometric(t, f, z, angle))
    # inverse-depth tau: the two cases above (sideways and oblique, parallax of many pixels),
    # then driving 2 m forwards past a point 63 m away, 30 px and 29 px from the focus of
    # expansion (parallax just under one pixel: z + tau far past infinity).
    for t, f, z in [((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), 10.0),
                    ((0.2, -0.05, 1.0), (0.3, 0.1, 0.948683298050514), 15.0),
                    ((0.0, 0.0, 2.0), (30 / fx, 0.0, 1.0), 63.0),
                    ((0.0, 0.0, 2.0), (29 / fx, 0.0, 1.0), 63.0)]:
        n = math.sqrt(sum(v * v for v in f))
        f = tuple(v / n for v in f)
        print("inverse tau", t, f, z, "->", "%.17g" % inverse_tau_geometric(t, f, z, angle),
              "rpg_svo %.17g" % inverse_tau_rpg_svo(t, f, z, angle))
