// `ratslam eval` on a small hand-written RESULT directory and DATASET.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval_test_util.hpp"
#include "ratslam_eval/cli.hpp"
#include "ratslam_eval/evaluate.hpp"
#include "ratslam_eval/io.hpp"

namespace ratslam::eval {
namespace {

using test::run_cli;
using test::TempDir;
using test::write_text;

constexpr double kPi = std::numbers::pi;

struct P {
  double x, y, th;
};
// A 1 m square walked counter-clockwise in 0.5 m steps, one frame per second, back to
// the start (frame 8).
const std::vector<P> kTruth{{0, 0, 0},        {0.5, 0, 0},        {1, 0, 0},
                            {1, 0.5, kPi / 2}, {1, 1, kPi / 2},    {0.5, 1, kPi},
                            {0, 1, kPi},       {0, 0.5, -kPi / 2}, {0, 0, -kPi / 2}};

std::string g(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

/// Writes DATASET (groundtruth.csv, odometry.csv) and RESULT (a map 2x too large,
/// rotated by 90 deg and shifted, as the trajectory; 3 experiences, 2 links, 2 closures).
void write_fixture(const std::filesystem::path& dataset, const std::filesystem::path& result) {
  std::string gt = "t,x,y,th\n";
  std::string odo = "t,vtrans,vrot\n";
  std::string tum;
  for (std::size_t i = 0; i < kTruth.size(); ++i) {
    const auto& p = kTruth[i];
    const double t = static_cast<double>(i);
    gt += g(t) + "," + g(p.x) + "," + g(p.y) + "," + g(p.th) + "\n";
    // Heading changes by +90 deg at frames 3, 5, 7, applied before the move.
    const double vrot = (i == 3 || i == 5 || i == 7) ? kPi / 2 : 0.0;
    odo += g(t) + "," + (i == 0 ? "0" : "0.5") + "," + g(vrot) + "\n";
    // Estimate: 2 R(90 deg) p + (10, 5), heading + 90 deg.
    const double ex = 10.0 - 2.0 * p.y, ey = 5.0 + 2.0 * p.x, eth = p.th + kPi / 2;
    tum += g(t) + " " + g(ex) + " " + g(ey) + " 0 0 0 " + g(std::sin(eth / 2)) + " " +
           g(std::cos(eth / 2)) + "\n";
  }
  write_text(dataset / "groundtruth.csv", gt);
  write_text(dataset / "odometry.csv", odo);
  write_text(result / "trajectory.tum", tum);
  write_text(result / "experiences.csv",
             "id,robot,seq,t,x,y,th,template_id\n"
             "0,0,0,0,10,5,1.5707963267948966,0\n"
             "1,0,1,2,10,7,1.5707963267948966,1\n"
             "2,0,2,4,8,7,3.1415926535897931,1\n");
  write_text(result / "links.csv",
             "from,to,d,heading,facing,dt\n0,1,2,0,0,2\n1,2,2,1.5707963267948966,1.5707963267948966,2\n");
  // Frame 8 (back at the start) onto the experience of t = 0: correct. Frame 6 at (0,1)
  // onto the place of t = 2, (1,0): wrong.
  write_text(result / "loop_closures.csv", "t,frame,from,to,to_t\n6,6,2,1,2\n8,8,2,0,0\n");
  write_text(result / "summary.json", R"({"frames": 9, "templates": 5, "experiences": 3, "links": 2})");
}

/// Expected SE(2) ATE of a copy scaled by 2: every point is off by its distance to the
/// centroid.
std::vector<double> expected_se2_errors() {
  double cx = 0, cy = 0;
  for (const auto& p : kTruth) {
    cx += p.x;
    cy += p.y;
  }
  cx /= static_cast<double>(kTruth.size());
  cy /= static_cast<double>(kTruth.size());
  std::vector<double> e;
  for (const auto& p : kTruth) e.push_back(std::hypot(p.x - cx, p.y - cy));
  return e;
}

TEST(EvalCli, PrintsAndWritesExpectedNumbers) {
  TempDir d;
  const auto dataset = d.path() / "dataset", result = d.path() / "result";
  write_fixture(dataset, result);
  const auto json_path = d.path() / "report.json";
  const auto r = run_cli(eval_main, {"eval", result.string(), "--truth", dataset.string(),
                                     "--json", json_path.string(), "--closure-tolerance", "0.3"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("9 matched of 9"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("templates      5"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("experiences    3"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("links          2"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("precision 0.500"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("recall 1.000"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("map Sim(2)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("odometry SE(2)"), std::string::npos) << r.out;

  const auto j = nlohmann::json::parse(test::read_text(json_path));
  const auto errs = expected_se2_errors();
  double s2 = 0, mx = 0;
  for (double e : errs) {
    s2 += e * e;
    mx = std::max(mx, e);
  }
  const auto& se2 = j["map"]["ate_se2"];
  EXPECT_EQ(se2["n"].get<int>(), 9);
  EXPECT_NEAR(se2["rmse"].get<double>(), std::sqrt(s2 / 9.0), 1e-9);
  EXPECT_NEAR(se2["max"].get<double>(), mx, 1e-9);
  EXPECT_NEAR(se2["transform"]["theta_deg"].get<double>(), -90.0, 1e-9);
  EXPECT_NEAR(se2["heading_rmse_deg"].get<double>(), 0.0, 1e-9);
  const auto& sim2 = j["map"]["ate_sim2"];
  EXPECT_NEAR(sim2["rmse"].get<double>(), 0.0, 1e-9);
  EXPECT_NEAR(sim2["transform"]["scale"].get<double>(), 0.5, 1e-12);

  // RPE, 1 m segments i -> i+2 (i = 0..6): the map's relative motions are twice the
  // truth's, so the error is |p(i+2) - p(i)|: 1 on straight pieces, sqrt(0.5) round the
  // corners (i = 1, 3, 5).
  const auto& l1 = j["map"]["rpe"]["per_length"][0];
  EXPECT_DOUBLE_EQ(l1["length"].get<double>(), 1.0);
  EXPECT_EQ(l1["segments"].get<int>(), 7);
  EXPECT_NEAR(l1["trans_error_per_m"].get<double>(), (4.0 + 3.0 * std::sqrt(0.5)) / 7.0, 1e-9);
  EXPECT_NEAR(j["map"]["rpe_sim2"]["trans_error_per_m"].get<double>(), 0.0, 1e-9);
  EXPECT_TRUE(j["map"]["rpe"]["per_length"][3]["trans_error_per_m"].is_null());  // 10 m

  // Odometry dead-reckoned from the first truth pose reproduces the truth.
  ASSERT_TRUE(j["odometry"].is_object());
  EXPECT_NEAR(j["odometry"]["ate_se2"]["rmse"].get<double>(), 0.0, 1e-9);
  EXPECT_NEAR(j["odometry"]["rpe"]["trans_error_per_m"].get<double>(), 0.0, 1e-9);

  const auto& lc = j["loop_closures"];
  EXPECT_EQ(lc["claimed"].get<int>(), 2);
  EXPECT_EQ(lc["correct"].get<int>(), 1);
  EXPECT_DOUBLE_EQ(lc["precision"].get<double>(), 0.5);
  EXPECT_EQ(lc["revisit_frames"].get<int>(), 1);  // frame 8 (4 m after frame 0 >= 1.5 m)
  EXPECT_DOUBLE_EQ(lc["recall"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(lc["tolerance"].get<double>(), 0.3);
  EXPECT_DOUBLE_EQ(lc["revisit_min_travel"].get<double>(), 1.5);

  const auto& c = j["counts"];
  EXPECT_EQ(c["templates"].get<int>(), 5);
  EXPECT_EQ(c["templates_referenced"].get<int>(), 2);
  EXPECT_EQ(c["experiences"].get<int>(), 3);
  EXPECT_EQ(c["links"].get<int>(), 2);
  EXPECT_EQ(c["loop_closures"].get<int>(), 2);
  EXPECT_EQ(c["pieces"].get<int>(), 1);
  EXPECT_NE(r.out.find("pieces         1\n"), std::string::npos) << r.out;
}

TEST(EvalCli, CountsThePiecesNoChainOfLinksJoins) {
  // Without the link 1 -> 2 experience 2 is a piece of its own (a robot that
  // lost track and never came back onto known ground).
  TempDir d;
  const auto dataset = d.path() / "dataset", result = d.path() / "result";
  write_fixture(dataset, result);
  // The fixture's map with these links (rows of links.csv) instead of its own.
  auto relink = [&](const std::vector<std::string>& rows) {
    std::string csv = "from,to,d,heading,facing,dt\n";
    for (const std::string& row : rows) csv += row + "\n";
    write_text(result / "links.csv", csv);
    write_text(result / "summary.json", R"({"frames": 9, "templates": 5, "experiences": 3, "links": )" +
                                            std::to_string(rows.size()) + "}");
  };
  relink({"0,1,2,0,0,2"});
  const EvalReport rep = evaluate(result, dataset);
  EXPECT_TRUE(rep.warnings.empty());
  EXPECT_EQ(rep.pieces, 2u);
  EXPECT_EQ(rep.largest_piece, 2u);
  EXPECT_NE(format_report(rep).find("pieces         2 (not linked to each other; the largest has 2 experiences)"),
            std::string::npos)
      << format_report(rep);
  // Linked backwards, in a ring: one piece.
  relink({"1,0,2,0,0,2", "2,1,2,0,0,2", "0,2,1,0,0,1"});
  EXPECT_EQ(evaluate(result, dataset).pieces, 1u);
}

TEST(EvalCli, DefaultToleranceMakesTheWrongClosureStillWrong) {
  TempDir d;
  const auto dataset = d.path() / "dataset", result = d.path() / "result";
  write_fixture(dataset, result);
  const EvalReport rep = evaluate(result, dataset);
  EXPECT_EQ(rep.closures.correct, 1u);       // (0,1) vs (1,0) is 1.41 m > 1 m
  EXPECT_EQ(rep.closures.revisit_frames, 0u);  // 5 m of travel needed, the route is 4 m
  EXPECT_FALSE(rep.closures.recall.has_value());
  EXPECT_TRUE(rep.warnings.empty());
}

TEST(EvalCli, BadArgumentsExit2) {
  EXPECT_EQ(run_cli(eval_main, {"eval"}).code, 2);
  EXPECT_EQ(run_cli(eval_main, {"eval", "/tmp"}).code, 2);  // no --truth
  const auto r = run_cli(eval_main, {"eval", "/tmp", "--truth", "/tmp", "--bogus"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--bogus"), std::string::npos);
  EXPECT_EQ(run_cli(eval_main, {"eval", "/tmp", "--truth", "/tmp", "--closure-tolerance", "-1"}).code, 2);
  EXPECT_EQ(run_cli(eval_main, {"eval", "/tmp", "--truth", "/tmp", "--closure-tolerance=abc"}).code, 2);
  EXPECT_EQ(run_cli(eval_main, {"eval", "/tmp", "--truth"}).code, 2);
  EXPECT_EQ(run_cli(eval_main, {"eval", "/tmp", "--truth="}).code, 2);
  EXPECT_EQ(run_cli(eval_main, {"eval", "/tmp", "--truth", "/tmp", "--rpe-lengths", "1,,5"}).code, 2);
  EXPECT_EQ(run_cli(eval_main, {"eval", "a", "b", "--truth", "/tmp"}).code, 2);
  EXPECT_EQ(run_cli(eval_main, {"eval", "--help"}).code, 0);
}

TEST(EvalCli, BadInputExit1NamingFileAndLine) {
  TempDir d;
  const auto dataset = d.path() / "dataset", result = d.path() / "result";
  write_fixture(dataset, result);
  write_text(result / "links.csv", "from,to,d,heading,facing,dt\n0,1,2,0,0,2\n1,2,2,x,0,2\n");
  auto r = run_cli(eval_main, {"eval", result.string(), "--truth", dataset.string()});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find((result / "links.csv").string() + ":3:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("heading"), std::string::npos) << r.err;

  std::filesystem::remove(result / "links.csv");
  r = run_cli(eval_main, {"eval", result.string(), "--truth", dataset.string()});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find((result / "links.csv").string()), std::string::npos) << r.err;

  r = run_cli(eval_main, {"eval", (d.path() / "missing").string(), "--truth", dataset.string()});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("missing"), std::string::npos) << r.err;
}

TEST(EvalCli, NoMatchingTimestampIsAnError) {
  TempDir d;
  const auto dataset = d.path() / "dataset", result = d.path() / "result";
  write_fixture(dataset, result);
  write_text(result / "trajectory.tum", "100.5 0 0 0 0 0 0 1\n101.5 1 0 0 0 0 0 1\n");
  const auto r = run_cli(eval_main, {"eval", result.string(), "--truth", dataset.string()});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("trajectory.tum"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("matches"), std::string::npos) << r.err;
}

TEST(EvalCli, UnwritableJsonExit1) {
  TempDir d;
  const auto dataset = d.path() / "dataset", result = d.path() / "result";
  write_fixture(dataset, result);
  const auto r = run_cli(eval_main, {"eval", result.string(), "--truth", dataset.string(), "--json",
                                     (d.path() / "no" / "such" / "r.json").string()});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("r.json"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace ratslam::eval
