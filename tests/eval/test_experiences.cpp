// The map over its experiences: each experience against its own robot's ground
// truth at its creation time, one SE(2) alignment for the whole (merged) map.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <vector>

#include "ratslam_eval/evaluate.hpp"

namespace ratslam::eval {
namespace {

std::vector<Pose2> line_truth(double y, int n) {
  std::vector<Pose2> t;
  for (int i = 0; i < n; ++i) t.push_back(Pose2{0.1 * i, 0.5 * i, y, 0.0});
  return t;
}

// Experiences of `robot` at the truth's times, moved by one rigid transform.
void add_moved(std::vector<Experience>& out, std::int64_t robot, const std::vector<Pose2>& truth, double rot,
               double tx, double ty) {
  for (const Pose2& p : truth) {
    Experience e;
    e.id = static_cast<std::int64_t>(out.size());
    e.robot = robot;
    e.t = p.t;
    e.x = std::cos(rot) * p.x - std::sin(rot) * p.y + tx;
    e.y = std::sin(rot) * p.x + std::cos(rot) * p.y + ty;
    out.push_back(e);
  }
}

TEST(EvalExperiences, TwoRobotsInOneRigidFrameHaveNoError) {
  const auto ta = line_truth(0.0, 20), tb = line_truth(3.0, 15);
  std::vector<Experience> exps;
  add_moved(exps, 0, ta, 0.8, 2.0, -1.0);
  add_moved(exps, 1, tb, 0.8, 2.0, -1.0);
  const ExperienceEval e = evaluate_experiences(exps, {{0, ta}, {1, tb}}, 1e-3);
  EXPECT_EQ(e.experiences, 35u);
  EXPECT_EQ(e.matched, 35u);
  EXPECT_LT(e.ate_se2.position.rmse, 1e-9);
  ASSERT_EQ(e.robots.size(), 2u);
  EXPECT_EQ(e.robots[1].matched, 15u);
  EXPECT_LT(e.robots[1].rmse, 1e-9);
}

TEST(EvalExperiences, OneAlignmentForTheWholeMapExposesARobotInTheWrongFrame) {
  // Robot 1's part is right in itself but 1 m off relative to robot 0's: the
  // joint alignment shows the error, each robot's own alignment does not.
  const auto ta = line_truth(0.0, 20), tb = line_truth(3.0, 20);
  std::vector<Experience> exps;
  add_moved(exps, 0, ta, 0.0, 0.0, 0.0);
  add_moved(exps, 1, tb, 0.0, 0.0, 1.0);
  const ExperienceEval e = evaluate_experiences(exps, {{0, ta}, {1, tb}}, 1e-3);
  EXPECT_NEAR(e.ate_se2.position.rmse, 0.5, 1e-6);  // the best fit splits the 1 m offset
  EXPECT_NEAR(e.robots[0].rmse, 0.5, 1e-6);
  EXPECT_NEAR(e.robots[1].rmse, 0.5, 1e-6);
  EXPECT_LT(e.robots[0].rmse_own, 1e-9);
  EXPECT_LT(e.robots[1].rmse_own, 1e-9);
}

// Both robots' odometry over-reads alike (the simulator's +3%): the map is
// right in shape but 3% too large. The rigid alignment shows that as error,
// the one with a scale takes it out and names the scale.
TEST(EvalExperiences, AMapTooLargeByOneScaleHasItsShapeRightUnderTheSim2Alignment) {
  const auto ta = line_truth(0.0, 20), tb = line_truth(3.0, 15);
  std::vector<Experience> exps;
  add_moved(exps, 0, ta, 0.3, 1.0, 2.0);
  add_moved(exps, 1, tb, 0.3, 1.0, 2.0);
  for (Experience& e : exps) e.x *= 1.03, e.y *= 1.03;
  const ExperienceEval e = evaluate_experiences(exps, {{0, ta}, {1, tb}}, 1e-3);
  EXPECT_GT(e.ate_se2.position.rmse, 0.05);
  EXPECT_LT(e.ate_sim2.position.rmse, 1e-9);
  EXPECT_NEAR(e.ate_sim2.transform.scale, 1.0 / 1.03, 1e-9);
  for (const ExperienceEval::Robot& r : e.robots) {
    EXPECT_GT(r.rmse_own, 0.01) << r.robot;
    EXPECT_LT(r.rmse_own_sim2, 1e-9) << r.robot;
    EXPECT_NEAR(r.scale_own, 1.0 / 1.03, 1e-9) << r.robot;
  }
  // A part bent out of shape is not put right by a scale.
  exps.back().y += 0.5;
  const ExperienceEval bent = evaluate_experiences(exps, {{0, ta}, {1, tb}}, 1e-3);
  EXPECT_GT(bent.robots[1].rmse_own_sim2, 0.05);
  EXPECT_LT(bent.robots[0].rmse_own_sim2, 1e-9);
}

TEST(EvalExperiences, RobotsWithoutTruthAreCountedNotEvaluated) {
  const auto ta = line_truth(0.0, 10), tb = line_truth(3.0, 10);
  std::vector<Experience> exps;
  add_moved(exps, 0, ta, 0.0, 0.0, 0.0);
  add_moved(exps, 7, tb, 0.0, 0.0, 0.0);
  exps.push_back(exps.front());
  exps.back().t = 99.0;  // no truth row near this time
  const ExperienceEval e = evaluate_experiences(exps, {{0, ta}}, 1e-3);
  EXPECT_EQ(e.experiences, 21u);
  EXPECT_EQ(e.matched, 10u);
  ASSERT_EQ(e.robots.size(), 2u);
  EXPECT_EQ(e.robots[0].experiences, 11u);
  EXPECT_EQ(e.robots[0].matched, 10u);
  EXPECT_FALSE(e.robots[1].has_truth);
  EXPECT_EQ(e.robots[1].matched, 0u);
}

}  // namespace
}  // namespace ratslam::eval
