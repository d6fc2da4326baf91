// Alignment and ATE: exact recovery of known transforms, known errors.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "ratslam_eval/metrics.hpp"

namespace ratslam::eval {
namespace {

std::vector<Pose2> wiggly_path() {
  // A non-degenerate, non-symmetric planar path with headings.
  std::vector<Pose2> p;
  for (int i = 0; i < 50; ++i) {
    const double s = 0.2 * i;
    p.push_back(Pose2{static_cast<double>(i), s + 0.3 * std::sin(s), 0.5 * s * s / 10.0 + std::cos(2 * s),
                      0.1 * i});
  }
  return p;
}

std::vector<Pose2> transformed(const std::vector<Pose2>& in, const Transform2& T) {
  std::vector<Pose2> out;
  for (const auto& p : in) out.push_back(T.apply(p));
  return out;
}

TEST(EvalAlign, RigidCopyHasZeroErrorAfterSe2) {
  const auto truth = wiggly_path();
  const Transform2 T{0.7, 1.0, 3.0, -2.0};
  const auto est = transformed(truth, T);
  const AteResult r = ate(est, truth, Alignment::SE2);
  EXPECT_LT(r.position.rmse, 1e-9);
  EXPECT_LT(r.position.max, 1e-9);
  EXPECT_LT(r.heading_rmse, 1e-9);
  // Without alignment the error is large: the test is able to fail.
  EXPECT_GT(ate(est, truth, Alignment::None).position.rmse, 1.0);
}

TEST(EvalAlign, RecoversKnownTransform) {
  const auto a = positions(wiggly_path());
  const Transform2 T{-2.1, 1.0, -4.5, 7.25};
  std::vector<Point2> b;
  for (const auto& p : a) b.push_back(T.apply(p));
  const Transform2 R = align_se2(a, b);
  EXPECT_NEAR(R.theta, -2.1, 1e-12);
  EXPECT_DOUBLE_EQ(R.scale, 1.0);
  EXPECT_NEAR(R.tx, -4.5, 1e-10);
  EXPECT_NEAR(R.ty, 7.25, 1e-10);

  const Transform2 S{2.9, 0.37, 1.5, 0.25};
  b.clear();
  for (const auto& p : a) b.push_back(S.apply(p));
  const Transform2 Q = align_sim2(a, b);
  EXPECT_NEAR(Q.theta, 2.9, 1e-12);
  EXPECT_NEAR(Q.scale, 0.37, 1e-12);
  EXPECT_NEAR(Q.tx, 1.5, 1e-10);
  EXPECT_NEAR(Q.ty, 0.25, 1e-10);
}

TEST(EvalAlign, ScaledCopyIsZeroAfterSim2ButNotAfterSe2) {
  const auto truth = wiggly_path();
  const Transform2 T{0.3, 2.5, -1.0, 4.0};  // the map is 2.5 times too large
  const auto est = transformed(truth, T);
  const AteResult sim = ate(est, truth, Alignment::Sim2);
  EXPECT_LT(sim.position.rmse, 1e-9);
  EXPECT_NEAR(sim.transform.scale, 1.0 / 2.5, 1e-12);
  EXPECT_NEAR(sim.transform.theta, -0.3, 1e-12);
  const AteResult se = ate(est, truth, Alignment::SE2);
  EXPECT_GT(se.position.rmse, 0.5);
  EXPECT_DOUBLE_EQ(se.transform.scale, 1.0);
}

TEST(EvalAlign, ScaledSquareHasKnownSe2Error) {
  // Unit square corners, estimate 2x larger about the centre and rotated: after SE(2)
  // alignment every corner is off by |corner - centre| = sqrt(0.5).
  const std::vector<Pose2> truth{{0, 0, 0, 0}, {1, 1, 0, 0}, {2, 1, 1, 0}, {3, 0, 1, 0}};
  const Transform2 T{std::numbers::pi / 2, 2.0, 10.0, 5.0};
  const auto est = transformed(truth, T);
  const AteResult r = ate(est, truth, Alignment::SE2);
  for (double v : {r.position.rmse, r.position.mean, r.position.median, r.position.max}) {
    EXPECT_NEAR(v, std::sqrt(0.5), 1e-12);
  }
  EXPECT_NEAR(r.transform.theta, -std::numbers::pi / 2, 1e-12);
}

TEST(EvalAte, KnownOffsetGivesKnownError) {
  const auto truth = wiggly_path();
  auto est = truth;
  for (auto& p : est) {
    p.x += 0.3;
    p.y -= 0.4;
  }
  const AteResult none = ate(est, truth, Alignment::None);
  EXPECT_NEAR(none.position.rmse, 0.5, 1e-12);
  EXPECT_NEAR(none.position.mean, 0.5, 1e-12);
  EXPECT_NEAR(none.position.median, 0.5, 1e-12);
  EXPECT_NEAR(none.position.max, 0.5, 1e-12);
  EXPECT_EQ(none.position.n, truth.size());
  // A constant offset is removed by alignment.
  EXPECT_LT(ate(est, truth, Alignment::SE2).position.rmse, 1e-9);
}

TEST(EvalAte, SymmetricOffsetsSurviveAlignment) {
  // Points on a line, estimate displaced sideways by +d,-d,-d,+d: the least-squares
  // alignment is the identity (no net offset, no correlation with x), so ATE = d.
  const double d = 0.25;
  const std::vector<Pose2> truth{{0, 0, 0, 0}, {1, 1, 0, 0}, {2, 2, 0, 0}, {3, 3, 0, 0}};
  auto est = truth;
  est[0].y += d;
  est[1].y -= d;
  est[2].y -= d;
  est[3].y += d;
  const AteResult r = ate(est, truth, Alignment::SE2);
  EXPECT_NEAR(r.transform.theta, 0.0, 1e-12);
  EXPECT_NEAR(r.position.rmse, d, 1e-12);
  EXPECT_NEAR(r.position.max, d, 1e-12);
}

TEST(EvalAte, StatsOfKnownErrors) {
  const ErrorStats s = error_stats({3.0, 1.0, 4.0, 2.0});
  EXPECT_EQ(s.n, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_NEAR(s.rmse, std::sqrt(30.0 / 4.0), 1e-15);
  EXPECT_DOUBLE_EQ(error_stats({5.0, 1.0, 2.0}).median, 2.0);
}

TEST(EvalAlign, InverseAndDegenerateInput) {
  const Transform2 T{1.1, 3.0, 2.0, -1.0};
  const Point2 p{0.3, -0.7};
  const Point2 q = T.inverse().apply(T.apply(p));
  EXPECT_NEAR(q.x, p.x, 1e-12);
  EXPECT_NEAR(q.y, p.y, 1e-12);
  // No points: identity. One point: translation only.
  const Transform2 I = align_sim2({}, {});
  EXPECT_EQ(I.theta, 0.0);
  EXPECT_EQ(I.scale, 1.0);
  const Transform2 O = align_sim2({{1, 2}}, {{4, 6}});
  EXPECT_EQ(O.theta, 0.0);
  EXPECT_EQ(O.scale, 1.0);
  EXPECT_DOUBLE_EQ(O.tx, 3.0);
  EXPECT_DOUBLE_EQ(O.ty, 4.0);
}

TEST(EvalDeadReckon, FollowsTheFormula) {
  // Drive 1 m east, turn left 90 deg while driving 1 m: th is updated before the move.
  const std::vector<OdometrySample> odo{{0.0, 0.0, 0.0}, {1.0, 1.0, 0.0}, {2.0, 1.0, std::numbers::pi / 2}};
  const auto p = dead_reckon(odo, Pose2{0.0, 5.0, 5.0, 0.0});
  ASSERT_EQ(p.size(), 3u);
  EXPECT_NEAR(p[1].x, 6.0, 1e-12);
  EXPECT_NEAR(p[1].y, 5.0, 1e-12);
  EXPECT_NEAR(p[2].x, 6.0, 1e-12);
  EXPECT_NEAR(p[2].y, 6.0, 1e-12);
  EXPECT_NEAR(p[2].th, std::numbers::pi / 2, 1e-12);
  EXPECT_DOUBLE_EQ(p[2].t, 2.0);
}

TEST(EvalMatchByTime, NearestWithinTolerance) {
  const std::vector<Pose2> truth{{0.0, 0, 0, 0}, {0.1, 1, 0, 0}, {0.2, 2, 0, 0}};
  const std::vector<Pose2> est{{0.0004, 0, 0, 0}, {0.15, 0, 0, 0}, {0.1999, 0, 0, 0}, {0.5, 0, 0, 0}};
  const TimeMatch m = match_by_time(est, truth, 1e-3);
  ASSERT_EQ(m.est_index.size(), 2u);
  EXPECT_EQ(m.est_index[0], 0u);
  EXPECT_EQ(m.truth_index[0], 0u);
  EXPECT_EQ(m.est_index[1], 2u);
  EXPECT_EQ(m.truth_index[1], 2u);
  EXPECT_NEAR(m.max_abs_dt, 4e-4, 1e-12);
}

}  // namespace
}  // namespace ratslam::eval
