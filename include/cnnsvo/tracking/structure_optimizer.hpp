#pragma once
// Structure optimisation (SVO section IV.C; rpg_svo optimizeStructure / Point::optimize): the
// points of the current frame that were refined longest ago are moved to minimise their
// unit-plane reprojection errors over all their keyframe observations, by Gauss-Newton with
// the keyframe poses fixed. An iteration that raises the error, or moves the point behind one
// of its cameras, is rolled back and stops; a point already behind one is left alone.
#include "cnnsvo/map/frame.hpp"

namespace cnnsvo::tracking {

struct StructureOptimizationOptions {
  int max_points = 20;     // structureoptim_max_pts
  int max_iterations = 10; // structureoptim_num_iter (CNN-SVO; SVO 1.0: 5)
  double eps = 1e-10;
};

// Refines one point from its observations (at least two; fewer leave it unchanged). Returns
// the number of iterations that were kept.
int optimizePoint(map::MapPoint& point, int max_iterations, double eps = 1e-10);

// Refines up to max_points of `frame`'s points, those with the oldest
// last_structure_optim_frame first, and stamps them with the frame's id. Returns how many.
int optimizeStructure(const map::Frame& frame, const StructureOptimizationOptions& options = {});

}  // namespace cnnsvo::tracking
