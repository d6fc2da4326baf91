// Plots: PNG size and content, SVG structure, CLI.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "eval_test_util.hpp"
#include "ratslam_eval/cli.hpp"
#include "ratslam_eval/plot.hpp"

namespace ratslam::eval {
namespace {

using test::run_cli;
using test::TempDir;
using test::write_text;

/// An L-shaped map: (0,0) -> (4,0) -> (4,4) through (2,0) and (4,2), 4 links.
MapData l_map() {
  MapData m;
  const double pts[5][2] = {{0, 0}, {2, 0}, {4, 0}, {4, 2}, {4, 4}};
  for (int i = 0; i < 5; ++i) {
    Experience e;
    e.id = i;
    e.t = i;
    e.x = pts[i][0];
    e.y = pts[i][1];
    m.experiences.push_back(e);
  }
  for (int i = 0; i < 4; ++i) m.links.push_back(Link{i, i + 1, 2.0, 0, 0, 1});
  for (int i = 0; i <= 8; ++i) {
    const double s = 0.5 * i;
    m.trajectory.push_back(Pose2{static_cast<double>(i), s <= 4 ? s : 4.0, s <= 4 ? 0.0 : s - 4, 0});
  }
  m.trajectory.back() = Pose2{8, 4, 4, 0};
  return m;
}

cv::Mat decode(const std::string& png) {
  const std::vector<std::uint8_t> buf(png.begin(), png.end());
  return cv::imdecode(buf, cv::IMREAD_COLOR);
}

bool is_background(const cv::Mat& img, double x, double y) {
  // Our pixel centres are at +0.5: pixel (col, row) covers [col, col+1).
  const auto& v = img.at<cv::Vec3b>(static_cast<int>(std::floor(y)), static_cast<int>(std::floor(x)));
  return v[0] == 255 && v[1] == 255 && v[2] == 255;
}

TEST(EvalPlot, PngHasSizeAndShowsLinks) {
  PlotOptions opt;
  opt.width = 640;
  opt.height = 480;
  const PlotScene scene = make_scene(l_map(), std::nullopt, opt);
  const std::string png = render_png(scene, opt);
  ASSERT_GT(png.size(), 100u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  const cv::Mat img = decode(png);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 640);
  EXPECT_EQ(img.rows, 480);

  const PlotLayout L = compute_layout(scene, opt);
  const PanelLayout& P = L.map;
  // Equal scale on both axes and the data inside the plotted range.
  EXPECT_LE(P.x_min, 0.0);
  EXPECT_GE(P.x_max, 4.0);
  EXPECT_LE(P.y_min, 0.0);
  EXPECT_GE(P.y_max, 4.0);
  EXPECT_NEAR((P.x_max - P.x_min) * P.pixels_per_metre, P.width, 1e-9);
  EXPECT_NEAR((P.y_max - P.y_min) * P.pixels_per_metre, P.height, 1e-9);
  // Points on the links (between the experience dots) are drawn...
  for (const auto& [x, y] : std::vector<std::pair<double, double>>{{1.0, 0.0}, {3.0, 0.0}, {4.0, 1.0}, {4.0, 3.0}}) {
    EXPECT_FALSE(is_background(img, P.px(x), P.py(y))) << "link point " << x << "," << y;
  }
  // ...and places away from the map are not.
  for (const auto& [x, y] : std::vector<std::pair<double, double>>{{1.0, 2.0}, {2.0, 3.5}, {0.5, 3.0}}) {
    EXPECT_TRUE(is_background(img, P.px(x), P.py(y))) << "empty point " << x << "," << y;
  }
}

/// Tiny well-formedness check: every tag closed in order, attributes quoted.
bool well_formed_xml(const std::string& s, std::string* why) {
  std::vector<std::string> stack;
  std::size_t i = 0;
  while ((i = s.find('<', i)) != std::string::npos) {
    const std::size_t end = s.find('>', i);
    if (end == std::string::npos) {
      *why = "unterminated tag";
      return false;
    }
    std::string tag = s.substr(i + 1, end - i - 1);
    i = end + 1;
    if (tag.empty()) { *why = "empty tag"; return false; }
    if (tag[0] == '?' || tag[0] == '!') continue;
    std::size_t quotes = 0;
    for (char c : tag) quotes += (c == '"');
    if (quotes % 2 != 0) { *why = "unbalanced quotes in <" + tag + ">"; return false; }
    if (tag[0] == '/') {
      const std::string name = tag.substr(1);
      if (stack.empty() || stack.back() != name) { *why = "mismatched </" + name + ">"; return false; }
      stack.pop_back();
      continue;
    }
    const bool self_closing = tag.back() == '/';
    const std::string name = tag.substr(0, tag.find_first_of(" \t\n/"));
    if (!self_closing) stack.push_back(name);
  }
  if (!stack.empty()) { *why = "unclosed <" + stack.back() + ">"; return false; }
  return true;
}

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t i = s.find(what); i != std::string::npos; i = s.find(what, i + 1)) ++n;
  return n;
}

TEST(EvalPlot, SvgIsWellFormedWithOneLinePerLink) {
  PlotOptions opt;
  opt.title = "L <shaped> & \"quoted\"";
  const PlotScene scene = make_scene(l_map(), std::nullopt, opt);
  const std::string svg = render_svg(scene, opt);
  std::string why;
  EXPECT_TRUE(well_formed_xml(svg, &why)) << why;
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find("width=\"800\" height=\"800\""), std::string::npos);
  EXPECT_EQ(count(svg, "<line "), 4u);
  EXPECT_EQ(count(svg, "<svg"), 1u);
  EXPECT_NE(svg.find("L &lt;shaped&gt; &amp; &quot;quoted&quot;"), std::string::npos);
  // 5 experience dots + start + end markers + legend samples (dot-type: 2).
  EXPECT_GE(count(svg, "<circle "), 7u);
  EXPECT_NE(svg.find("x (m)"), std::string::npos);

  // A link to a missing experience is skipped, not drawn to garbage.
  MapData m = l_map();
  m.links.push_back(Link{0, 99, 1, 0, 0, 1});
  EXPECT_EQ(count(render_svg(make_scene(m, std::nullopt, opt), opt), "<line "), 4u);
}

TEST(EvalPlot, TruthOverlayIsAlignedIntoTheMapFrame) {
  MapData m = l_map();
  // Truth = trajectory rotated by 90 deg and shifted: after the SE(2) fit it coincides
  // with the trajectory.
  std::vector<Pose2> truth;
  for (const auto& p : m.trajectory) truth.push_back(Pose2{p.t, -p.y + 3.0, p.x - 1.0, p.th + 1.5707963267948966});
  PlotOptions opt;
  const PlotScene scene = make_scene(m, truth, opt);
  ASSERT_TRUE(scene.has_truth);
  ASSERT_EQ(scene.truth.size(), truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    EXPECT_NEAR(scene.truth[i].x, m.trajectory[i].x, 1e-9);
    EXPECT_NEAR(scene.truth[i].y, m.trajectory[i].y, 1e-9);
  }
  const std::string svg = render_svg(scene, opt);
  EXPECT_EQ(count(svg, "<polyline "), 1u);
  EXPECT_NE(svg.find("ground truth (SE(2)-aligned)"), std::string::npos);
  EXPECT_EQ(count(svg, "<line "), 4u);

  opt.truth_layout = TruthLayout::SideBySide;
  const PlotScene side = make_scene(m, truth, opt);
  const PlotLayout L = compute_layout(side, opt);
  ASSERT_TRUE(L.truth_panel.has_value());
  EXPECT_GT(L.truth_panel->left, L.map.left + L.map.width);
  EXPECT_DOUBLE_EQ(L.truth_panel->pixels_per_metre, L.map.pixels_per_metre);
  EXPECT_DOUBLE_EQ(side.truth[2].x, truth[2].x);  // not moved
  const cv::Mat img = decode(render_png(side, opt));
  EXPECT_EQ(img.cols, 800);

  // No matching timestamps: refused.
  for (auto& p : truth) p.t += 50.0;
  opt.truth_layout = TruthLayout::Overlay;
  EXPECT_THROW(make_scene(m, truth, opt), InputError);
}

TEST(EvalPlot, NiceTicks) {
  EXPECT_DOUBLE_EQ(nice_tick_step(10.0, 5), 2.0);
  EXPECT_DOUBLE_EQ(nice_tick_step(1.0, 4), 0.2);  // 0.25 -> 0.2
  EXPECT_DOUBLE_EQ(nice_tick_step(70.0, 6), 10.0);
  EXPECT_DOUBLE_EQ(nice_tick_step(0.0, 6), 1.0);
}

TEST(EvalPlotCli, WritesPngAndSvgFromAResultDirectory) {
  TempDir d;
  const auto result = d.path() / "result";
  write_text(result / "experiences.csv",
             "id,robot,seq,t,x,y,th,template_id\n0,0,0,0,0,0,0,0\n1,0,1,1,1,0,0,1\n2,1,0,2,1,1,0,2\n");
  write_text(result / "links.csv", "from,to,d,heading,facing,dt\n0,1,1,0,0,1\n1,2,1,0,0,1\n");
  write_text(result / "trajectory.tum", "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 1 1 0 0 0 0 1\n");
  write_text(d.path() / "dataset" / "groundtruth.csv", "t,x,y,th\n0,5,5,0\n1,6,5,0\n2,6,6,0\n");

  const auto png = d.path() / "map.png";
  auto r = run_cli(plot_main, {"plot", result.string(), "-o", png.string(), "--width", "500",
                               "--height", "400", "--title", "test"});
  ASSERT_EQ(r.code, 0) << r.err;
  const cv::Mat img = cv::imread(png.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 500);
  EXPECT_EQ(img.rows, 400);

  const auto svg = d.path() / "map.svg";
  r = run_cli(plot_main, {"plot", result.string(), "-o", svg.string(), "--truth",
                          (d.path() / "dataset").string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string text = test::read_text(svg);
  EXPECT_EQ(count(text, "<line "), 2u);
  EXPECT_NE(text.find("robot 1"), std::string::npos);  // two robots: per-robot legend
  EXPECT_EQ(count(text, "<polyline "), 1u);

  EXPECT_EQ(run_cli(plot_main, {"plot", result.string()}).code, 2);                        // no -o
  EXPECT_EQ(run_cli(plot_main, {"plot", result.string(), "-o", "x.jpg"}).code, 2);          // format
  EXPECT_EQ(run_cli(plot_main, {"plot", result.string(), "-o", svg.string(), "--width", "10"}).code, 2);
  EXPECT_EQ(run_cli(plot_main, {"plot", result.string(), "-o", svg.string(), "--nope"}).code, 2);

  write_text(result / "links.csv", "from,to,d,heading,facing,dt\n0,1,1,0,0,1\n1,2\n");
  r = run_cli(plot_main, {"plot", result.string(), "-o", svg.string()});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find((result / "links.csv").string() + ":3:"), std::string::npos) << r.err;
  EXPECT_EQ(run_cli(plot_main, {"plot", (d.path() / "none").string(), "-o", svg.string()}).code, 1);
}

}  // namespace
}  // namespace ratslam::eval
