// The experience map solved by least squares (Gauss-Newton over the
// experiences' SE(2) poses, sparse Cholesky), beyond OpenRatSLAM: its
// relaxation moves both ends of every link by a fixed share of their
// disagreement, pass after pass, so a robot's odometry and a join between two
// robots pull alike (but for exp_peer_correction) and a long loop's closure
// takes thousands of passes to reach round it. The solve weighs every link by
// how far it can be trusted and finds, in a few steps, the poses that agree
// best with all of them at once. Used at rest only (ExperienceMapParams::
// exp_solve_at_rest): it allocates (Eigen's sparse matrices), memory and time
// growing with the map, so never on the per-frame path.
#pragma once

#include <cstdint>

#include "ratslam/experience_map.hpp"
#include "ratslam/params.hpp"

namespace ratslam {

// How far a link can be trusted: standard deviations of where it puts its
// `to` end in its `from` end's frame (m, either axis) and of its facing
// (rad). A robot's own link is odometry; a link between two robots'
// experiences (a join, or a switch onto a peer's place) says "the same place"
// because two views matched.
struct PoseGraphSigmas {
    double own_m = 0.0, own_rad = 0.0;
    double peer_m = 0.0, peer_rad = 0.0;
};

PoseGraphSigmas pose_graph_sigmas(const ExperienceMapParams& p);

struct PoseGraphResult {
    bool solved = false;  // false: nothing to solve, or the system was singular (map unchanged)
    int iterations = 0;
    // The sum over links of their squared residuals over their sigmas².
    double cost_before = 0.0, cost_after = 0.0;
};

// Gauss-Newton steps that stop once no pose moves by more than this (m or
// rad), and at most so many of them: from a relaxed map two to six do.
inline constexpr double kPoseGraphStepTolerance = 1e-6;
inline constexpr int kPoseGraphMaxIterations = 20;

// Moves every experience of `em` to its least-squares pose; experience
// `anchor` stays where it is (the solution is otherwise free to move as a
// whole). Links only: an experience no link reaches stays put.
PoseGraphResult solve_pose_graph(ExperienceMap& em, const PoseGraphSigmas& sigmas,
                                 int max_iterations = kPoseGraphMaxIterations, std::uint32_t anchor = 0);

// solve_pose_graph with the map's own sigmas when exp_solve_at_rest is 1 and
// the map is not solved already (ExperienceMap::solved: nothing changed it
// since its last solve); otherwise nothing (not solved).
PoseGraphResult solve_at_rest(ExperienceMap& em, const ExperienceMapParams& p);

}  // namespace ratslam
