// The evaluation on the shared real dataset (KITTI 07, first 160 frames), when present.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "eval_test_util.hpp"
#include "ratslam_eval/evaluate.hpp"
#include "ratslam_eval/io.hpp"

namespace ratslam::eval {
namespace {

TEST(EvalSharedData, Kitti07GroundTruthAsTheMap) {
  const std::filesystem::path ds = std::filesystem::path(RATSLAM_SHARED_DIR) / "datasets" / "kitti07-160";
  if (!std::filesystem::exists(ds / "groundtruth.csv")) GTEST_SKIP() << "no " << ds;
  const auto truth = read_groundtruth(ds / "groundtruth.csv");
  ASSERT_EQ(truth.size(), 160u);

  // A "map" whose trajectory is the ground truth itself, written with 6 decimals in t
  // like the dataset: every pose matches, the map's errors are zero.
  test::TempDir d;
  std::string tum;
  for (const auto& p : truth) {
    char line[200];
    std::snprintf(line, sizeof line, "%.6f %.17g %.17g 0 0 0 %.17g %.17g\n", p.t, p.x, p.y,
                  std::sin(p.th / 2), std::cos(p.th / 2));
    tum += line;
  }
  test::write_text(d.path() / "trajectory.tum", tum);
  test::write_text(d.path() / "experiences.csv", "id,robot,seq,t,x,y,th,template_id\n0,0,0,0,0,0,0,0\n");
  test::write_text(d.path() / "links.csv", "from,to,d,heading,facing,dt\n");
  test::write_text(d.path() / "loop_closures.csv", "t,frame,from,to,to_t\n");

  const EvalReport r = evaluate(d.path(), ds);
  EXPECT_EQ(r.map.matched, 160u);
  EXPECT_LT(r.map.ate_se2.position.rmse, 1e-6);
  EXPECT_LT(r.map.rpe.trans_per_m, 1e-6);
  // 90.6 m route: the 50 m segments exist, the 100 m ones do not.
  EXPECT_GT(r.map.rpe.per_length[5].segments, 0u);
  EXPECT_EQ(r.map.rpe.per_length[6].segments, 0u);
  // The odometry is derived from the ground truth: dead reckoning stays within a metre
  // and its heading follows the truth.
  ASSERT_TRUE(r.odometry.has_value());
  EXPECT_LT(r.odometry->ate_se2.position.rmse, 1.0);
  EXPECT_LT(r.odometry->rpe.rot_per_m, 1e-4);
  // No revisit in these frames (SOURCE.md).
  EXPECT_EQ(r.closures.revisit_frames, 0u);
  EXPECT_EQ(r.closures.claimed, 0u);
}

}  // namespace
}  // namespace ratslam::eval
