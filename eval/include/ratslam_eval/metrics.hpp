// ratslam_eval: trajectory and loop-closure metrics.
//
// Alignment (align_se2 / align_sim2)
//   Closed-form least squares of Umeyama (1991), "Least-squares estimation of
//   transformation parameters between two point patterns", IEEE TPAMI 13(4), restricted
//   to 2-D: for point pairs (a_i, b_i) find s, R(theta), t minimising
//     sum_i |b_i - (s R a_i + t)|^2.
//   With means mu_a, mu_b, centred points a'_i, b'_i, sigma_a^2 = 1/n sum |a'_i|^2 and
//   the cross-covariance S = 1/n sum b'_i a'_i^T, the optimal proper rotation in 2-D is
//     theta = atan2(S_yx - S_xy, S_xx + S_yy)
//   (Umeyama's R = U diag(1, det(U)det(V)) V^T reduces to this), the optimal scale is
//     s = sqrt((S_xx + S_yy)^2 + (S_yx - S_xy)^2) / sigma_a^2      (= tr(DS)/sigma_a^2)
//   and t = mu_b - s R mu_a. align_se2 fixes s = 1.
//   Degenerate input: no pairs -> identity; all a_i equal -> no rotation, s = 1, pure
//   translation of the means.
//
// ATE (absolute trajectory error): after aligning the estimated positions onto the
//   ground truth, statistics (RMSE, mean, median, max) of |b_i - T(a_i)|; also the RMSE
//   of the heading error wrap(th_est + theta - th_true).
//
// RPE (relative error per metre travelled), after KITTI (Geiger, Lenz, Urtasun 2012,
//   "Are we ready for autonomous driving? The KITTI vision benchmark suite"):
//   for every start index i and every segment length L, the end index j is the first
//   index whose ground-truth travelled distance from i is >= L. With relative motions
//   Q = T_true(i)^-1 T_true(j) and P = T_est(i)^-1 T_est(j) (SE(2)), the error is
//   E = Q^-1 P; the translation error per metre is |trans(E)| / L and the rotation
//   error per metre |angle(E)| / L. Averages are over all segments of one length and,
//   for "overall", over all segments of all lengths. The estimate's relative
//   translation can be multiplied by a scale (the Sim(2) scale) first.
//   No alignment is needed: the relative motions are independent of the world frame.
//
// Loop closures (closure_metrics; also docs/evaluation.md):
//   - A closure (row of loop_closures.csv) claims that the place at time t is the place
//     of time to_t. It is correct when the ground-truth positions at t and to_t (nearest
//     truth rows within 1 ms) are at most `tolerance` apart (default 1 m). A closure whose
//     t or to_t has no truth row is "unverifiable" and counts as claimed, not correct.
//     Precision = correct / claimed.
//   - Ground-truth revisit frames: frame i is a revisit when an earlier frame j lies
//     within `tolerance` of it, the ground-truth travel from j to i is at least
//     `revisit_min_travel` (default 5 x tolerance, so standing still or a slow pass
//     through the tolerance disc is not a revisit) and t_i - t_j >= `revisit_min_time`
//     (default 0).
//   - A revisit frame is recalled when a correct closure occurs at a frame whose
//     ground-truth travelled distance is within `recall_window` (default: tolerance) of
//     the revisit frame's. Recall = recalled revisit frames / revisit frames.
//   - Episodes: maximal runs of consecutive revisit frames; an episode is recalled when
//     one of its frames is. Episode recall = recalled episodes / episodes.
#pragma once

#include <cstddef>
#include <optional>
#include <vector>

#include "ratslam_eval/types.hpp"

namespace ratslam::eval {

/// x -> s R(theta) x + t.
struct Transform2 {
  double theta = 0.0;
  double scale = 1.0;
  double tx = 0.0;
  double ty = 0.0;

  [[nodiscard]] Point2 apply(Point2 p) const;
  [[nodiscard]] Pose2 apply(const Pose2& p) const;  ///< also rotates the heading
  [[nodiscard]] Transform2 inverse() const;
};

/// Least-squares rigid alignment mapping `from` onto `to` (same length, pairs by index).
Transform2 align_se2(const std::vector<Point2>& from, const std::vector<Point2>& to);
/// Least-squares similarity alignment (rotation, translation and scale).
Transform2 align_sim2(const std::vector<Point2>& from, const std::vector<Point2>& to);

std::vector<Point2> positions(const std::vector<Pose2>& poses);

/// Summary statistics of a list of errors.
struct ErrorStats {
  std::size_t n = 0;
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;
  double max = 0.0;
};
ErrorStats error_stats(std::vector<double> errors);

struct AteResult {
  Transform2 transform;          ///< estimate -> truth
  ErrorStats position;           ///< metres
  double heading_rmse = 0.0;     ///< radians
};
enum class Alignment { None, SE2, Sim2 };
/// ATE of `est` against `truth` (same length, pairs by index) after the given alignment.
AteResult ate(const std::vector<Pose2>& est, const std::vector<Pose2>& truth,
              Alignment alignment);

struct RpeSegmentStats {
  double length = 0.0;         ///< segment length L (m of ground-truth travel)
  std::size_t segments = 0;    ///< number of segments found
  double trans_per_m = 0.0;    ///< mean |trans error| / L (m/m); 0 when segments == 0
  double rot_per_m = 0.0;      ///< mean |rot error| / L (rad/m)
};
struct RpeResult {
  std::vector<RpeSegmentStats> per_length;
  std::size_t segments = 0;    ///< all lengths together
  double trans_per_m = 0.0;
  double rot_per_m = 0.0;
};
/// Default segment lengths (m): 1, 2, 5, 10, 20, 50, 100.
std::vector<double> default_rpe_lengths();
/// RPE of `est` against `truth` (same length, pairs by index). `scale` multiplies the
/// estimate's relative translations. `step` is the stride between start indices (>= 1).
RpeResult rpe(const std::vector<Pose2>& est, const std::vector<Pose2>& truth,
              const std::vector<double>& lengths, double scale = 1.0, std::size_t step = 1);

/// Ground-truth travelled distance at every index (cumulative, starts at 0).
std::vector<double> travelled(const std::vector<Pose2>& truth);

/// Dead-reckons odometry from `start`: for every row i >= 1 with dt = t[i] - t[i-1]:
/// th += vrot*dt; x += vtrans*dt*cos(th); y += vtrans*dt*sin(th). Row 0 gets `start`
/// (with t = odo[0].t).
std::vector<Pose2> dead_reckon(const std::vector<OdometrySample>& odo, const Pose2& start);

/// Pairs of indices (est index, truth index) matched by timestamp: for every estimate the
/// nearest truth row, kept when |dt| <= tolerance. `truth` must be sorted by t.
struct TimeMatch {
  std::vector<std::size_t> est_index;
  std::vector<std::size_t> truth_index;
  double max_abs_dt = 0.0;
};
TimeMatch match_by_time(const std::vector<Pose2>& est, const std::vector<Pose2>& truth,
                        double tolerance = 1e-3);
/// Index of the truth row nearest to t within tolerance, if any. `truth` sorted by t.
std::optional<std::size_t> nearest_in_time(const std::vector<Pose2>& truth, double t,
                                           double tolerance = 1e-3);

/// Parameters of the loop-closure evaluation (see docs/evaluation.md).
struct ClosureParams {
  double tolerance = 1.0;  ///< m: a closure is correct when the true positions at t and
                           ///< to_t are within this distance; also the revisit radius.
  /// A frame is a revisit when its true position is within `tolerance` of the true
  /// position of an earlier frame from which the robot has since travelled at least
  /// this far (m) and that is at least `revisit_min_time` s earlier. < 0: 5 * tolerance.
  double revisit_min_travel = -1.0;
  double revisit_min_time = 0.0;
  /// A revisit frame is recalled when a correct closure happens at a frame whose
  /// ground-truth travelled distance differs from the revisit frame's by at most this
  /// (m). < 0: use `tolerance`.
  double recall_window = -1.0;
  double time_tolerance = 1e-3;  ///< s, to look the closure times up in the truth
};

struct ClosureResult {
  std::size_t claimed = 0;        ///< rows of loop_closures.csv
  std::size_t correct = 0;
  std::size_t unverifiable = 0;   ///< t or to_t not found in the truth (counted incorrect)
  std::optional<double> precision;  ///< correct / claimed; empty when claimed == 0
  std::size_t revisit_frames = 0;
  std::size_t recalled_frames = 0;
  std::optional<double> recall;     ///< recalled_frames / revisit_frames
  std::size_t revisit_episodes = 0;  ///< maximal runs of consecutive revisit frames
  std::size_t recalled_episodes = 0; ///< episodes with at least one recalled frame
  std::optional<double> episode_recall;
  std::vector<bool> closure_correct;  ///< per claimed closure
  std::vector<bool> is_revisit;       ///< per truth frame
  double min_travel_used = 0.0;
  double window_used = 0.0;
};
/// Precision and recall of `closures` against the ground truth `truth` (sorted by t).
ClosureResult closure_metrics(const std::vector<LoopClosure>& closures,
                              const std::vector<Pose2>& truth, const ClosureParams& params);

/// Per-frame revisit flags of the rule above (O(n^2) worst case, pruned by travel).
std::vector<bool> revisit_frames(const std::vector<Pose2>& truth, double tolerance,
                                 double min_travel, double min_time);

}  // namespace ratslam::eval
