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

/// l_map's five experiences made at these pose cells (x, y, th) of 30 x 30 x 36 cells.
void put_in_cells(MapData& m, const double (&cells)[5][3]) {
  m.pc_dim_xy = 30;
  m.pc_dim_th = 36;
  for (std::size_t i = 0; i < 5; ++i) {
    m.experiences[i].pc_x = cells[i][0];
    m.experiences[i].pc_y = cells[i][1];
    m.experiences[i].pc_th = cells[i][2];
  }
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

/// The text of the n-th (0-based) `<g class="NAME">` group of an SVG, up to its "</g>".
std::string svg_group(const std::string& svg, const std::string& name, std::size_t n) {
  const std::string open = "<g class=\"" + name + "\">";
  std::size_t at = svg.find(open);
  for (std::size_t k = 0; k < n && at != std::string::npos; ++k) at = svg.find(open, at + 1);
  if (at == std::string::npos) return {};
  return svg.substr(at, svg.find("</g>", at) - at);
}

/// The numbers of attribute `attr` of the first element `tag` in `text`.
double svg_attribute(const std::string& text, const std::string& tag, const std::string& attr) {
  const std::size_t at = text.find("<" + tag + " ");
  if (at == std::string::npos) return NAN;
  const std::size_t v = text.find(" " + attr + "=\"", at);
  return v == std::string::npos ? NAN : std::stod(text.substr(v + attr.size() + 3));
}

TEST(EvalPlot, AMarkIsADiamondAtItsPlaceWithALegendEntry) {
  PlotOptions opt;
  PlotScene scene = make_scene(l_map(), std::nullopt, opt);
  const std::string plain = render_svg(scene, opt);
  EXPECT_EQ(plain.find("class=\"marks\""), std::string::npos);
  EXPECT_EQ(plain.find(">merge<"), std::string::npos);
  scene.marks = {{4.0, 2.0}};
  const std::string svg = render_svg(scene, opt);
  const std::string marks = svg_group(svg, "marks", 0);
  ASSERT_FALSE(marks.empty());
  EXPECT_EQ(count(marks, "<polyline "), 1u);
  // Its first point is the top corner, 9 px above the place.
  const PlotLayout L = compute_layout(scene, opt);
  const std::size_t pts = marks.find("points=\"");
  ASSERT_NE(pts, std::string::npos);
  double x = 0, y = 0;
  ASSERT_EQ(std::sscanf(marks.c_str() + pts + 8, "%lf,%lf", &x, &y), 2);
  EXPECT_NEAR(x, L.map.px(4.0), 0.01);
  EXPECT_NEAR(y, L.map.py(2.0) - 9.0, 0.01);
  EXPECT_NE(svg.find(">merge<"), std::string::npos);
  // A mark outside the map widens the range to show it.
  scene.marks = {{10.0, -3.0}};
  const PlotLayout wide = compute_layout(scene, opt);
  EXPECT_GE(wide.map.x_max, 10.0);
  EXPECT_LE(wide.map.y_min, -3.0);
}

TEST(EvalPlot, ASheetLaysItsPanelsOutRowByRowEachAPlotOfItsOwn) {
  std::vector<SheetPanel> panels;
  for (int i = 0; i < 5; ++i) {
    SheetPanel p;
    MapData m = l_map();
    for (auto& e : m.experiences) e.x *= (i + 1);  // each panel its own scale
    p.scene = make_scene(m, std::nullopt, PlotOptions{});
    p.caption = "(" + std::string(1, static_cast<char>('a' + i)) + ") panel";
    panels.push_back(p);
  }
  SheetOptions so;
  so.columns = 2;
  so.title = "sheet";
  const SheetGrid g = sheet_grid(panels.size(), so);
  EXPECT_EQ(g.columns, 2);
  EXPECT_EQ(g.rows, 3);
  EXPECT_EQ(g.panel_width, 520);
  EXPECT_EQ(g.width, 1040);
  EXPECT_EQ(g.height, g.top + 3 * 520);
  EXPECT_GT(g.top, 0);
  const std::string svg = render_sheet_svg(panels, so);
  std::string why;
  EXPECT_TRUE(well_formed_xml(svg, &why)) << why;
  EXPECT_EQ(count(svg, "<g class=\"panel\">"), 5u);
  EXPECT_EQ(count(svg, "<line "), 5u * 4u);  // every panel's links
  for (const auto& p : panels) EXPECT_NE(svg.find(">" + p.caption + "<"), std::string::npos) << p.caption;
  EXPECT_NE(svg.find(">sheet<"), std::string::npos);
  // Each panel's frame is the single plot's, moved to its cell of the grid.
  PlotOptions cell;
  cell.width = g.panel_width;
  cell.height = g.panel_height;
  cell.title = panels[0].caption;
  const PlotLayout L = compute_layout(panels[0].scene, cell);
  for (std::size_t i = 0; i < panels.size(); ++i) {
    const std::string axes = svg_group(svg_group(svg, "panel", i) + "</g>", "axes", 0);
    const double col = static_cast<double>(i % 2), row = static_cast<double>(i / 2);
    EXPECT_NEAR(svg_attribute(axes, "rect", "x"), L.map.left + col * g.panel_width, 0.01) << i;
    EXPECT_NEAR(svg_attribute(axes, "rect", "y"), L.map.top + g.top + row * g.panel_height, 0.01) << i;
  }
  const cv::Mat img = decode(render_sheet_png(panels, so));
  EXPECT_EQ(img.cols, g.width);
  EXPECT_EQ(img.rows, g.height);
  // By default up to three to a row; a cell too small for a plot is refused.
  EXPECT_EQ(sheet_grid(7, SheetOptions{}).columns, 3);
  EXPECT_EQ(sheet_grid(2, SheetOptions{}).columns, 2);
  SheetOptions tiny;
  tiny.width = 500;
  tiny.height = 500;
  EXPECT_THROW(sheet_grid(3, tiny), std::invalid_argument);
  EXPECT_THROW(sheet_grid(0, SheetOptions{}), std::invalid_argument);
}

TEST(EvalPlot, InPoseCellsEachExperienceIsWhereItWasMadeInTheCells) {
  MapData m = l_map();
  EXPECT_THROW(pose_cell_view(m), InputError);  // a replay directory's map has no cells
  const double cells[5][3] = {{1, 2, 0}, {3, 2, 1}, {5, 2, 2}, {5, 4, 3}, {29, 4, 4}};
  put_in_cells(m, cells);
  const MapData v = pose_cell_view(m);
  ASSERT_EQ(v.experiences.size(), 5u);
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(v.experiences[i].x, cells[i][0]);
    EXPECT_EQ(v.experiences[i].y, cells[i][1]);
    EXPECT_EQ(v.experiences[i].th, cells[i][2]);
    EXPECT_EQ(v.experiences[i].id, m.experiences[i].id);
  }
  // The last link wraps round the torus (cell 5 to cell 29 is 6 cells the other way): not drawn.
  EXPECT_EQ(v.links.size(), 3u);
  EXPECT_TRUE(v.trajectory.empty());
  // The axes say cells.
  PlotOptions opt;
  opt.unit = "cells";
  const std::string svg = render_svg(make_scene(v, std::nullopt, opt), opt);
  EXPECT_NE(svg.find(">x (cells)<"), std::string::npos);
  EXPECT_NE(svg.find(">y (cells)<"), std::string::npos);
  EXPECT_EQ(count(svg, "<line "), 3u);
}

// The thesis's figure 21 draws the pose cells as a box, the heading upwards.
TEST(EvalPlot, InTheObliqueViewOfThePoseCellsTheHeadingIsUpwardsAndTheBoxACube) {
  const CellBox box{30, 36};
  const Point2 origin = oblique_cell_point(box, 0, 0, 0);
  EXPECT_NEAR(origin.x, 0.0, 1e-12);
  EXPECT_NEAR(origin.y, 0.0, 1e-12);
  // x to the front right, y into the picture (left and up), the heading straight up.
  const Point2 x = oblique_cell_point(box, 30, 0, 0), y = oblique_cell_point(box, 0, 30, 0);
  const Point2 th = oblique_cell_point(box, 0, 0, 36);
  EXPECT_NEAR(x.x, 30 * std::cos(M_PI / 6), 1e-9);
  EXPECT_NEAR(x.y, 30 * std::sin(M_PI / 6) * std::sin(M_PI / 6), 1e-9);
  EXPECT_NEAR(y.x, -30 * std::sin(M_PI / 6), 1e-9);
  EXPECT_NEAR(y.y, 30 * std::cos(M_PI / 6) * std::sin(M_PI / 6), 1e-9);
  EXPECT_NEAR(th.x, 0.0, 1e-12);
  // A whole turn is drawn as long as a side of x: a cube of 30 cells, seen tilted by 30 degrees.
  EXPECT_NEAR(th.y, 30 * std::cos(M_PI / 6), 1e-9);
  // The projection is linear: a cell is the sum of its three steps.
  const Point2 p = oblique_cell_point(box, 5, 7, 9);
  EXPECT_NEAR(p.x, (5 * x.x + 7 * y.x + 9 * th.x / 36 * 30) / 30, 1e-9);
  EXPECT_NEAR(p.y, (5 * x.y + 7 * y.y) / 30 + 9 * th.y / 36, 1e-9);

  MapData m = l_map();
  EXPECT_THROW(pose_cell_view_3d(m), InputError);
  // Link 2-3 wraps round the heading (cell 2 to 35 is 3 cells the other way), 3-4 round x.
  const double cells[5][3] = {{1, 2, 0}, {3, 2, 1}, {5, 2, 2}, {5, 4, 35}, {29, 4, 34}};
  put_in_cells(m, cells);
  const MapData v = pose_cell_view_3d(m);
  ASSERT_EQ(v.experiences.size(), 5u);
  for (std::size_t i = 0; i < 5; ++i) {
    const Point2 at = oblique_cell_point(box, cells[i][0], cells[i][1], cells[i][2]);
    EXPECT_EQ(v.experiences[i].x, at.x);
    EXPECT_EQ(v.experiences[i].y, at.y);
  }
  ASSERT_EQ(v.links.size(), 2u);
  EXPECT_EQ(v.links[1].to, 2);
  EXPECT_EQ(pose_cell_view(m).links.size(), 3u);  // in the plane the heading does not wrap

  // The box is drawn instead of the axes, whole, and each experience where the layout puts it.
  PlotOptions opt;
  opt.unit = "cells";
  PlotScene scene = make_scene(v, std::nullopt, opt);
  scene.cell_box = box;
  const std::string svg = render_svg(scene, opt);
  EXPECT_NE(svg.find(">heading (deg)<"), std::string::npos);
  EXPECT_NE(svg.find(">x (cells)<"), std::string::npos);
  EXPECT_EQ(count(svg, "<line "), 2u);
  const PlotLayout L = compute_layout(scene, opt);
  for (int xi : {0, 30})
    for (int yi : {0, 30})
      for (int ti : {0, 36}) {
        const Point2 k = oblique_cell_point(box, xi, yi, ti);
        EXPECT_GE(L.map.px(k.x), L.map.left);
        EXPECT_LE(L.map.px(k.x), L.map.left + L.map.width);
        EXPECT_GE(L.map.py(k.y), L.map.top);
        EXPECT_LE(L.map.py(k.y), L.map.top + L.map.height);
      }
  const cv::Mat img = decode(render_png(scene, opt));
  EXPECT_FALSE(is_background(img, L.map.px(v.experiences[1].x), L.map.py(v.experiences[1].y)));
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

/// A replay output directory of three experiences, two of robot 0 and one of robot 1.
void write_two_robot_result(const std::filesystem::path& result) {
  write_text(result / "experiences.csv",
             "id,robot,seq,t,x,y,th,template_id\n0,0,0,0,0,0,0,0\n1,0,1,1,1,0,0,1\n2,1,0,2,1,1,0,2\n");
  write_text(result / "links.csv", "from,to,d,heading,facing,dt\n0,1,1,0,0,1\n1,2,1,0,0,1\n");
  write_text(result / "trajectory.tum", "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 1 1 0 0 0 0 1\n");
}

TEST(EvalPlotCli, WritesPngAndSvgFromAResultDirectory) {
  TempDir d;
  const auto result = d.path() / "result";
  write_two_robot_result(result);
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

TEST(EvalPlotCli, SeveralResultsMakeASheetWithCaptionsAndMarks) {
  TempDir d;
  const auto result = d.path() / "result";
  write_two_robot_result(result);
  const std::string r = result.string();
  const auto svg = d.path() / "sheet.svg";
  auto run = run_cli(plot_main, {"plot", r, "--caption", "(a) first", r, "--caption", "(b) second", "--mark", "1:0",
                                 r, "-o", svg.string(), "--title", "three"});
  ASSERT_EQ(run.code, 0) << run.err;
  EXPECT_NE(run.out.find("3 maps, 3 x 1 panels"), std::string::npos) << run.out;
  const std::string text = test::read_text(svg);
  EXPECT_EQ(count(text, "<g class=\"panel\">"), 3u);
  EXPECT_NE(text.find(">(a) first<"), std::string::npos);
  EXPECT_NE(text.find(">(b) second<"), std::string::npos);
  EXPECT_EQ(count(text, "<g class=\"marks\">"), 1u);  // the mark is the second panel's only

  // An experience named as a mark is drawn where the map has it: the same as its place.
  const auto by_id = d.path() / "by_id.svg", by_place = d.path() / "by_place.svg";
  ASSERT_EQ(run_cli(plot_main, {"plot", r, "--mark", "1:0", "-o", by_id.string()}).code, 0);
  ASSERT_EQ(run_cli(plot_main, {"plot", r, "--mark", "1,1", "-o", by_place.string()}).code, 0);
  EXPECT_EQ(test::read_text(by_id), test::read_text(by_place));
  ASSERT_EQ(run_cli(plot_main, {"plot", r, "--mark", "0,1", "-o", by_place.string()}).code, 0);
  EXPECT_NE(test::read_text(by_id), test::read_text(by_place));

  // An experience the map does not hold is named; a caption needs its RESULT; the
  // ground truth is one robot's, so not for a sheet.
  run = run_cli(plot_main, {"plot", r, "--mark", "1:7", "-o", by_id.string()});
  EXPECT_EQ(run.code, 1);
  EXPECT_NE(run.err.find("--mark 1:7"), std::string::npos) << run.err;
  EXPECT_EQ(run_cli(plot_main, {"plot", "--caption", "x", r, "-o", svg.string()}).code, 2);
  EXPECT_EQ(run_cli(plot_main, {"plot", r, "--mark", "1", "-o", svg.string()}).code, 2);
  EXPECT_EQ(run_cli(plot_main, {"plot", r, r, "--truth", r, "-o", svg.string()}).code, 2);
  EXPECT_EQ(run_cli(plot_main, {"plot", r, r, "--width", "300", "--height", "300", "-o", svg.string()}).code, 1);
  // Pose cells need a map file; they are not metres, so no ground truth.
  run = run_cli(plot_main, {"plot", r, "--pose-cells", "-o", svg.string()});
  EXPECT_EQ(run.code, 1);
  EXPECT_NE(run.err.find("map.rsm"), std::string::npos) << run.err;
  EXPECT_EQ(run_cli(plot_main, {"plot", r, "--pose-cells", "--truth", r, "-o", svg.string()}).code, 2);
  // Seen obliquely, a point in the picture means nothing: a mark names an experience.
  EXPECT_EQ(run_cli(plot_main, {"plot", r, "--mark", "1,2", "--pose-cells-3d", "-o", svg.string()}).code, 2);
  EXPECT_EQ(run_cli(plot_main, {"plot", r, "--pose-cells", "--pose-cells-3d", "-o", svg.string()}).code, 2);
  EXPECT_EQ(run_cli(plot_main, {"plot", r, "--pose-cells-3d", "-o", svg.string()}).code, 1);
}

}  // namespace
}  // namespace ratslam::eval
