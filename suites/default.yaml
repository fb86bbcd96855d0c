# The default cnnsvo-suite: synthetic street drives along excerpts of KITTI odometry ground
# truth (rendered on first use into the cache, with exact depth; the depth prior is the
# simulated network), the two seed priors, 5 runs each. Trajectory files are read from the
# data folder (--data-dir, default ../shared/data of the source tree); a drive whose file is
# missing is reported as skipped.
runs: 5
priors: [cnn, svo]
depth: simulated
params: cnnsvo
size: 1241x376
sequences:
  - name: kitti00-left-turn      # 109 m, heading +86 deg
    trajectory: kitti_gt/00.txt
    first: 0
    frames: 150
  - name: kitti00-right-turn     # 100 m, heading -97 deg
    trajectory: kitti_gt/00.txt
    first: 300
    frames: 150
  - name: kitti05-straight       # 142 m, heading -5 deg
    trajectory: kitti_gt/05.txt
    first: 600
    frames: 150
  - name: kitti07-exposure       # 84 m; over-exposed 50-65, blank 90-93
    trajectory: kitti_gt/07.txt
    first: 0
    frames: 150
    faults: "overexpose:50-65:gain=4,blank:90-93"
  - name: curves
    path: curves
    frames: 150
