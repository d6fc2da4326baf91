// Readers: good files parse, malformed ones name the file and the line.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "eval_test_util.hpp"
#include "ratslam_eval/io.hpp"

namespace ratslam::eval {
namespace {

using test::TempDir;
using test::write_text;

/// Runs f, expects an InputError whose message contains every one of `parts`.
template <typename F>
void expect_input_error(F&& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "no InputError thrown";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << msg << " lacks " << p;
  }
}

TEST(EvalReaders, ParseGoodFiles) {
  TempDir d;
  write_text(d.path() / "gt.csv", "t,x,y,th\r\n0,1.5,-2,0.25\r\n\r\n0.1,+2,3e-1,-1\r\n");
  const auto gt = read_groundtruth(d.path() / "gt.csv");
  ASSERT_EQ(gt.size(), 2u);
  EXPECT_DOUBLE_EQ(gt[0].x, 1.5);
  EXPECT_DOUBLE_EQ(gt[1].y, 0.3);
  EXPECT_DOUBLE_EQ(gt[1].th, -1.0);

  // Columns are found by name, in any order; extra ones are ignored.
  write_text(d.path() / "e.csv",
             "id,robot,seq,t,x,y,th,template_id,extra\n0,0,0,0.5,1,2,0.1,7,x\n1,1,0,0.6,3,4,0.2,8,y\n");
  const auto e = read_experiences(d.path() / "e.csv");
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[1].robot, 1);
  EXPECT_EQ(e[1].template_id, 8);
  EXPECT_DOUBLE_EQ(e[0].t, 0.5);

  write_text(d.path() / "o.csv", "vrot,t,vtrans\n0.5,0,1\n0.25,0.1,2\n");
  const auto o = read_odometry(d.path() / "o.csv");
  ASSERT_EQ(o.size(), 2u);
  EXPECT_DOUBLE_EQ(o[1].vrot, 0.25);
  EXPECT_DOUBLE_EQ(o[1].vtrans, 2.0);

  // TUM: heading from the quaternion of a rotation by th about z.
  const double th = 2.5;
  write_text(d.path() / "t.tum", "# comment\n1.0 2 3 0 0 0 " + std::to_string(std::sin(th / 2)) + " " +
                                     std::to_string(std::cos(th / 2)) + "\n2.0  4\t5 0 0 0 -1 0\n");
  const auto t = read_tum(d.path() / "t.tum");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_NEAR(t[0].th, th, 1e-6);
  EXPECT_DOUBLE_EQ(t[1].x, 4.0);
  EXPECT_NEAR(std::fabs(t[1].th), std::numbers::pi, 1e-12);

  write_text(d.path() / "lc.csv", "t,frame,from,to,to_t\n5.5,55,10,2,1.25\n");
  const auto lc = read_loop_closures(d.path() / "lc.csv");
  ASSERT_EQ(lc.size(), 1u);
  EXPECT_EQ(lc[0].frame, 55);
  EXPECT_DOUBLE_EQ(lc[0].to_t, 1.25);
}

TEST(EvalReaders, MalformedLinesNameFileAndLine) {
  TempDir d;
  const auto links = d.path() / "links.csv";
  write_text(links, "from,to,d,heading,facing,dt\n0,1,1,0,0,1\n1,2,1,0,0\n");
  expect_input_error([&] { read_links(links); }, {links.string() + ":3:", "expected 6 fields, found 5"});

  const auto exps = d.path() / "experiences.csv";
  write_text(exps, "id,robot,seq,t,x,y,th,template_id\n0,0,0,0,abc,0,0,0\n");
  expect_input_error([&] { read_experiences(exps); }, {exps.string() + ":2:", "column 'x'", "abc"});

  write_text(exps, "id,robot,seq,t,x,y,th,template_id\n0,0,0,0,1,0,0,0\n2,0,1,0,1,0,0,0\n");
  expect_input_error([&] { read_experiences(exps); }, {exps.string() + ":3:", "id 2"});

  write_text(exps, "id,robot,seq,t,x,y,template_id\n0,0,0,0,1,0,0\n");
  expect_input_error([&] { read_experiences(exps); }, {exps.string() + ":1:", "no column 'th'"});

  const auto gt = d.path() / "groundtruth.csv";
  write_text(gt, "t,x,y,th\n0,0,0,0\n1,0,nan,0\n");
  expect_input_error([&] { read_groundtruth(gt); }, {gt.string() + ":3:", "not finite"});
  write_text(gt, "t,x,y,th\n0,0,0,0\n\n0,1,0,0\n");
  expect_input_error([&] { read_groundtruth(gt); }, {gt.string() + ":4:", "strictly increasing"});
  write_text(gt, "");
  expect_input_error([&] { read_groundtruth(gt); }, {gt.string(), "empty"});

  const auto tum = d.path() / "trajectory.tum";
  write_text(tum, "0 0 0 0 0 0 0 1\n1 0 0 0 0 0 1\n");
  expect_input_error([&] { read_tum(tum); }, {tum.string() + ":2:", "expected 8"});

  const auto lc = d.path() / "loop_closures.csv";
  write_text(lc, "t,frame,from,to,to_t\n1,2.5,0,1,0\n");
  expect_input_error([&] { read_loop_closures(lc); }, {lc.string() + ":2:", "column 'frame'", "integer"});

  const auto js = d.path() / "summary.json";
  write_text(js, "{\n  \"templates\": 3,\n  \"links\": \n}\n");
  expect_input_error([&] { read_summary_counts(js); }, {js.string(), "line 4"});

  expect_input_error([&] { read_links(d.path() / "nope.csv"); }, {(d.path() / "nope.csv").string(), "not found"});
}

TEST(EvalReaders, MapDataChecksLinkEndpoints) {
  TempDir d;
  write_text(d.path() / "experiences.csv", "id,robot,seq,t,x,y,th,template_id\n0,0,0,0,0,0,0,0\n1,0,1,1,1,0,0,1\n");
  write_text(d.path() / "links.csv", "from,to,d,heading,facing,dt\n0,1,1,0,0,1\n\n1,5,1,0,0,1\n");
  expect_input_error([&] { load_map_data(d.path()); }, {(d.path() / "links.csv").string() + ":4:", "1 -> 5"});
  write_text(d.path() / "links.csv", "from,to,d,heading,facing,dt\n0,1,1,0,0,1\n");
  const MapData m = load_map_data(d.path());
  EXPECT_EQ(m.experiences.size(), 2u);
  EXPECT_EQ(m.links.size(), 1u);
  EXPECT_TRUE(m.trajectory.empty());  // trajectory.tum is optional for plots
}

TEST(EvalReaders, SummaryCounts) {
  TempDir d;
  write_text(d.path() / "s.json", R"({"frames": 10, "num_templates": 12, "experiences": {"count": 7}, "map": {"n_links": 9}})");
  const auto c = read_summary_counts(d.path() / "s.json");
  EXPECT_EQ(c.templates, 12);
  EXPECT_EQ(c.experiences, 7);
  EXPECT_EQ(c.links, 9);
}

TEST(EvalAtomicWrite, ReplacesContentAndLeavesNoTemporary) {
  TempDir d;
  const auto f = d.path() / "out.json";
  write_file_atomic(f, "first");
  write_file_atomic(f, "second");
  EXPECT_EQ(test::read_text(f), "second");
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(d.path())) ++n;
  EXPECT_EQ(n, 1u);
  EXPECT_THROW(write_file_atomic(d.path() / "no_such_dir" / "x.json", "x"), std::runtime_error);
}

TEST(EvalWrapAngle, Range) {
  EXPECT_NEAR(wrap_angle(3 * std::numbers::pi / 2), -std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(wrap_angle(-std::numbers::pi), std::numbers::pi, 1e-12);
  EXPECT_NEAR(wrap_angle(0.5), 0.5, 1e-15);
}

}  // namespace
}  // namespace ratslam::eval
