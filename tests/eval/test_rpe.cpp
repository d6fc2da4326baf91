// Relative error per metre on hand-made trajectories.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "ratslam_eval/metrics.hpp"

namespace ratslam::eval {
namespace {

/// 11 poses along x, 0.5 m apart (5 m in total), t = index.
std::vector<Pose2> line() {
  std::vector<Pose2> p;
  for (int i = 0; i <= 10; ++i) p.push_back(Pose2{static_cast<double>(i), 0.5 * i, 0.0, 0.0});
  return p;
}

TEST(EvalRpe, LastPoseDisplacedSideways) {
  const auto truth = line();
  auto est = truth;
  est.back().y += 0.3;  // only segments ending at the last pose see an error of 0.3 m
  const RpeResult r = rpe(est, truth, {1.0, 2.0, 5.0, 10.0});
  ASSERT_EQ(r.per_length.size(), 4u);
  // L = 1: segments i -> i+2 for i = 0..8 (9 segments), one with error 0.3.
  EXPECT_EQ(r.per_length[0].segments, 9u);
  EXPECT_NEAR(r.per_length[0].trans_per_m, 0.3 / 1.0 / 9.0, 1e-12);
  // L = 2: i -> i+4 for i = 0..6 (7 segments), one with error 0.3.
  EXPECT_EQ(r.per_length[1].segments, 7u);
  EXPECT_NEAR(r.per_length[1].trans_per_m, 0.3 / 2.0 / 7.0, 1e-12);
  // L = 5: only 0 -> 10.
  EXPECT_EQ(r.per_length[2].segments, 1u);
  EXPECT_NEAR(r.per_length[2].trans_per_m, 0.3 / 5.0, 1e-12);
  // L = 10: longer than the trajectory.
  EXPECT_EQ(r.per_length[3].segments, 0u);
  EXPECT_EQ(r.segments, 17u);
  EXPECT_NEAR(r.trans_per_m, (0.3 / 1.0 + 0.3 / 2.0 + 0.3 / 5.0) / 17.0, 1e-12);
  EXPECT_NEAR(r.rot_per_m, 0.0, 1e-12);
}

TEST(EvalRpe, HeadingErrorIsRotationOnly) {
  const auto truth = line();
  auto est = truth;
  est.back().th += 0.1;
  const RpeResult r = rpe(est, truth, {5.0});
  ASSERT_EQ(r.per_length[0].segments, 1u);
  EXPECT_NEAR(r.per_length[0].trans_per_m, 0.0, 1e-12);
  EXPECT_NEAR(r.per_length[0].rot_per_m, 0.1 / 5.0, 1e-12);
}

TEST(EvalRpe, ScaleErrorAndItsCorrection) {
  const auto truth = line();
  auto est = truth;
  for (auto& p : est) p.x *= 1.1;  // odometry 10 % long
  const RpeResult r = rpe(est, truth, {1.0, 2.0});
  EXPECT_NEAR(r.per_length[0].trans_per_m, 0.1, 1e-12);
  EXPECT_NEAR(r.per_length[1].trans_per_m, 0.1, 1e-12);
  EXPECT_NEAR(rpe(est, truth, {1.0}, 1.0 / 1.1).trans_per_m, 0.0, 1e-12);
}

TEST(EvalRpe, RelativeMotionInTheStartPoseFrame) {
  // Truth turns left at the corner; the estimate is a rotated, shifted copy with a
  // heading that differs by the same rotation: zero relative error. Then an estimate
  // whose heading is wrong at the start of each segment: the relative translation is
  // seen rotated, so the error is non-zero.
  const std::vector<Pose2> truth{{0, 0, 0, 0}, {1, 1, 0, 0}, {2, 1, 1, 1.5707963267948966}};
  const Transform2 T{0.4, 1.0, 7.0, -3.0};
  std::vector<Pose2> est;
  for (const auto& p : truth) est.push_back(T.apply(p));
  EXPECT_NEAR(rpe(est, truth, {1.0, 2.0}).trans_per_m, 0.0, 1e-12);

  auto bad = truth;
  bad[0].th = 0.5;  // first segment (0 -> 1, 1 m) seen rotated by -0.5 rad
  const RpeResult r = rpe(bad, truth, {1.0});
  ASSERT_EQ(r.per_length[0].segments, 2u);
  // |R(-0.5) (1,0) - (1,0)| = 2 sin(0.25) for the first segment, 0 for the second.
  EXPECT_NEAR(r.per_length[0].trans_per_m, 2.0 * std::sin(0.25) / 2.0, 1e-12);
}

}  // namespace
}  // namespace ratslam::eval
