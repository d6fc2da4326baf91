// Loop-closure precision and recall on a hand-made out-and-back route.
#include <gtest/gtest.h>

#include <vector>

#include "ratslam_eval/metrics.hpp"

namespace ratslam::eval {
namespace {

/// Frames 0..40, t = i s: out along x at 1 m per frame to x = 20 (frame 20), then back
/// to x = 0. Travelled distance at frame i is i metres.
std::vector<Pose2> out_and_back() {
  std::vector<Pose2> p;
  for (int i = 0; i <= 40; ++i) {
    const double x = i <= 20 ? i : 40 - i;
    p.push_back(Pose2{static_cast<double>(i), x, 0.0, i <= 20 ? 0.0 : 3.14159});
  }
  return p;
}

TEST(EvalRevisits, RuleOnOutAndBack) {
  // Tolerance 1 m, 5 m of travel: frame i (x = 40 - i) revisits frame j (x = j) when
  // |40 - i - j| <= 1 and i - j >= 5, i.e. from frame 22 (x = 18, j = 17) on.
  const auto flags = revisit_frames(out_and_back(), 1.0, 5.0, 0.0);
  for (int i = 0; i <= 40; ++i) EXPECT_EQ(flags[static_cast<std::size_t>(i)], i >= 22) << "frame " << i;
  // 30 m of travel: i - j >= 30 and j >= 39 - i: i >= 34.5.
  const auto far = revisit_frames(out_and_back(), 1.0, 30.0, 0.0);
  for (int i = 0; i <= 40; ++i) EXPECT_EQ(far[static_cast<std::size_t>(i)], i >= 35) << "frame " << i;
  // A time gap rule: 38 s between the visits.
  const auto late = revisit_frames(out_and_back(), 1.0, 0.0, 38.0);
  for (int i = 0; i <= 40; ++i) EXPECT_EQ(late[static_cast<std::size_t>(i)], i >= 39) << "frame " << i;
}

TEST(EvalClosures, PrecisionAndRecall) {
  const auto truth = out_and_back();
  const std::vector<LoopClosure> closures{
      {25.0, 25, 24, 15, 15.0},   // x = 15 onto x = 15: correct
      {30.0, 30, 29, 11, 11.0},   // x = 10 onto x = 11: 1 m, correct (tolerance inclusive)
      {35.0, 35, 34, 2, 2.0},     // x = 5 onto x = 2: wrong
      {38.0, 38, 37, 99, 100.0},  // to_t not in the truth: unverifiable, counted wrong
  };
  ClosureParams params;  // tolerance 1 m, min travel 5 m, window 1 m
  const ClosureResult r = closure_metrics(closures, truth, params);
  EXPECT_EQ(r.claimed, 4u);
  EXPECT_EQ(r.correct, 2u);
  EXPECT_EQ(r.unverifiable, 1u);
  ASSERT_TRUE(r.precision.has_value());
  EXPECT_DOUBLE_EQ(*r.precision, 0.5);
  EXPECT_EQ(r.closure_correct, (std::vector<bool>{true, true, false, false}));
  EXPECT_DOUBLE_EQ(r.min_travel_used, 5.0);
  EXPECT_DOUBLE_EQ(r.window_used, 1.0);
  // Revisit frames 22..40 (19); recalled within 1 m of travel of the correct closures at
  // frames 25 and 30: 24, 25, 26, 29, 30, 31.
  EXPECT_EQ(r.revisit_frames, 19u);
  EXPECT_EQ(r.recalled_frames, 6u);
  ASSERT_TRUE(r.recall.has_value());
  EXPECT_DOUBLE_EQ(*r.recall, 6.0 / 19.0);
  EXPECT_EQ(r.revisit_episodes, 1u);
  EXPECT_EQ(r.recalled_episodes, 1u);

  params.recall_window = 2.0;  // 23..27 and 28..32
  EXPECT_EQ(closure_metrics(closures, truth, params).recalled_frames, 10u);

  params.tolerance = 0.5;  // the 1 m closure becomes wrong; revisits need |dx| <= 0.5
  const ClosureResult tight = closure_metrics(closures, truth, params);
  EXPECT_EQ(tight.correct, 1u);
  EXPECT_DOUBLE_EQ(*tight.precision, 0.25);
}

TEST(EvalClosures, NothingClaimedNothingToRecall) {
  const std::vector<Pose2> truth{{0, 0, 0, 0}, {1, 1, 0, 0}, {2, 2, 0, 0}};
  const ClosureResult r = closure_metrics({}, truth, ClosureParams{});
  EXPECT_EQ(r.claimed, 0u);
  EXPECT_FALSE(r.precision.has_value());
  EXPECT_EQ(r.revisit_frames, 0u);
  EXPECT_FALSE(r.recall.has_value());
}

TEST(EvalClosures, SeparateEpisodes) {
  // A figure of two loops through the origin: at frames 8 and 16 the robot is back at
  // (0,0) (each loop is a 2x2 m square, 8 m); two episodes, the closure only at the first.
  std::vector<Pose2> truth;
  const double sq[8][2] = {{0, 0}, {1, 0}, {2, 0}, {2, 1}, {2, 2}, {1, 2}, {0, 2}, {0, 1}};
  for (int i = 0; i <= 16; ++i) {
    const auto& c = sq[i % 8];
    truth.push_back(Pose2{static_cast<double>(i), c[0], i >= 8 ? -c[1] : c[1], 0.0});
  }
  ClosureParams params;
  params.tolerance = 0.5;
  params.revisit_min_travel = 3.0;
  const std::vector<LoopClosure> closures{{8.0, 8, 7, 0, 0.0}};
  const ClosureResult r = closure_metrics(closures, truth, params);
  // Frame 8 revisits 0; frames 9, 10 lie on the shared edge (x axis) and revisit 1, 2;
  // frames 15 (0,-1) no; 16 (0,0) revisits 0 and 8.
  EXPECT_EQ(r.revisit_frames, 4u);
  EXPECT_EQ(r.revisit_episodes, 2u);
  EXPECT_EQ(r.recalled_frames, 1u);  // window 0.5 m: frame 8 only
  EXPECT_EQ(r.recalled_episodes, 1u);
  EXPECT_DOUBLE_EQ(*r.episode_recall, 0.5);
}

}  // namespace
}  // namespace ratslam::eval
