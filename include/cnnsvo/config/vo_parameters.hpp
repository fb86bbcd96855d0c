#pragma once
// Every parameter of the visual odometry, named as in rpg_svo's param files
// (../shared/data/calib/vo_kitti.yaml). The default is CNN-SVO's set (reference section 1.5);
// SVO 1.0's set is the named alternative "svo". A YAML file overrides any of them.
#include <string>
#include <vector>

namespace cnnsvo::config {

struct VoParameters {
  // Features and grids
  int grid_size = 30;                     // px cell for detection and reprojection
  int n_pyr_levels = 4;                   // FAST levels; feature alignment searches 0..n-1
  int fast_threshold = 20;                // FAST intensity threshold
  double triang_min_corner_score = 30;    // Shi-Tomasi threshold (SVO 1.0: 20)
  int max_fts = 200;                      // reprojected matches per frame (SVO 1.0: 120)
  // Sparse image alignment
  int klt_max_level = 4, klt_min_level = 2;
  int sparse_img_align_iter = 10;         // SVO 1.0: 30
  bool sparse_img_align_plane_patches = false;  // not in SVO: patches warped with the motion
  // Reprojection
  int reproj_max_n_kfs = 20;              // overlapping keyframes searched (SVO 1.0: 10)
  double reproj_thresh = 2.0;             // (unused by SVO's code either; kept for the files)
  int subpix_n_iter = 10;                 // feature alignment iterations
  // Pose and structure optimisation
  double poseoptim_thresh = 2.0;          // px, outlier threshold
  int poseoptim_num_iter = 10;
  int structureoptim_max_pts = 20;
  int structureoptim_num_iter = 10;       // SVO 1.0: 5
  // Tracking quality and keyframes
  int quality_min_fts = 50;
  int quality_max_drop_fts = 150;         // SVO 1.0: 40
  int min_num_features_kf = 100;          // at or below: new keyframe (CNN-SVO; SVO: none, 0)
  double kfselect_mindist = 0.01;         // in median scene depths (SVO 1.0: 0.12)
  bool use_motion_model = true;           // constant-velocity prior (SVO 1.0: false)
  // Map
  // Map size, the farthest keyframe removed beyond it; 0 = unlimited (SVO 1.0: 10). CNN-SVO's
  // vo_kitti.yaml has 0, and an unlimited map grows by each keyframe's pyramid and features
  // (0.19 MB at 640x192; with a keyframe almost every frame, 1.1 GB after 5000 frames). At 100
  // two 600-frame curves drives ran bit for bit as unlimited (stop-and-go: 169.9 against
  // 172.2 mm); 20 and 50 drifted more (docs/BENCHMARKS.md, twenty-seventh session).
  int max_n_kfs = 100;
  int core_n_kfs = 5;                     // keyframes in local BA (SVO 1.0: 3)
  int core_n_kfs_df = 5;                  // previous keyframes re-fed to the depth filter
  // Bundle adjustment
  int loba_num_iter = 10;                 // 0 disables local BA (SVO 1.0: 0)
  double loba_thresh = 2.0;               // px
  double loba_robust_huber_width = 1.0;   // x loba_thresh
  // Initialisation
  double init_min_disparity = 20;         // px, median (SVO 1.0: 50)
  int init_min_tracked = 120;             // SVO 1.0: 50
  int init_min_inliers = 40;              // KLT + homography: triangulated inliers
  double map_scale = 1.0;                 // KLT + homography: median depth of the first map
  // Depth filter
  double seed_convergence_sigma2_thresh = 50;  // sigma < z_range / thresh (SVO 1.0: 200)
  // The seeds held to sigma < mu / seed_convergence_relative_thresh instead: "none" (CNN-SVO's
  // and SVO's test for every seed), "cnn" (those that start from the network's depth) or "all".
  // A CNN seed's sigma0 = mu / 6 is relative to its depth; under z_range / 50 a far one passes
  // at its first match and keeps the network's error (reference section 1.8, analysis): 37 % of
  // converged CNN seeds within 2 % of the truth, against 95-99 % under "cnn". But "cnn" leaves
  // the tracker 28 % fewer matches (far seeds stay seeds), so it is not the default
  // (docs/BENCHMARKS.md, thirty-second session).
  std::string seed_convergence_relative = "none";
  double seed_convergence_relative_thresh = 25;
  int seed_max_n_kfs = 3;                 // seeds are dropped after this many keyframes

  // Where these values came from ("parameter set cnnsvo", or "FILE (over parameter set
  // cnnsvo)" for a --config file), not a parameter: the checks that need the image size run
  // later, and their errors name it.
  std::string source = "parameter set cnnsvo";
};

VoParameters cnnSvoParameters();  // the default
VoParameters svoParameters();     // SVO 1.0 (ROS defaults, vo_fast-like)
// "cnnsvo" or "svo"; InputError otherwise.
VoParameters namedParameters(const std::string& name);

// Reads `path` over `base`: every known key sets its field (type errors are InputErrors that
// name the file and key); keys of vo_kitti.yaml that have no meaning here (paths, markers,
// the model file) and unknown keys are reported in `warnings`, one line each.
VoParameters loadVoParameters(const std::string& path, const VoParameters& base,
                              std::vector<std::string>& warnings);

// Consistency (positive sizes, levels in order, ...): InputError naming `source` and the key.
void validate(const VoParameters& p, const std::string& source);

}  // namespace cnnsvo::config
