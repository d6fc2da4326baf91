// ratslam_eval: experience-map plots (PNG through OpenCV, SVG as text). See plot.hpp.
#include "ratslam_eval/plot.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ratslam_eval/io.hpp"
#include "ratslam_eval/metrics.hpp"

namespace ratslam::eval {

namespace {

namespace fs = std::filesystem;

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
};

constexpr Rgb kBlack{0, 0, 0};
constexpr Rgb kGrey{110, 110, 110};
constexpr Rgb kTruth{214, 39, 40};  // red: ground truth
constexpr Rgb kMark{0, 0, 0};       // marked places (merges)
// Per-robot colours (the first is the single-robot map colour); no red, kept for truth.
constexpr Rgb kRobot[] = {{31, 119, 180}, {44, 160, 44},  {148, 103, 189}, {255, 127, 14},
                          {140, 86, 75},  {227, 119, 194}, {23, 190, 207},  {188, 189, 34}};
constexpr std::size_t kRobotColours = sizeof(kRobot) / sizeof(kRobot[0]);

Rgb darker(Rgb c) {
  return Rgb{static_cast<std::uint8_t>(c.r * 6 / 10), static_cast<std::uint8_t>(c.g * 6 / 10),
             static_cast<std::uint8_t>(c.b * 6 / 10)};
}

enum class Anchor { Start, Middle, End };

/// Upper bound of the width of one character relative to the text size, for both back
/// ends (Hershey simplex is about 0.82, SVG sans-serif about 0.55 em = 0.79).
constexpr double kCharWidth = 0.85;

/// Drawing primitives in pixel coordinates, implemented by the PNG and SVG back ends.
class Canvas {
 public:
  virtual ~Canvas() = default;
  /// A link of the map (the SVG back end writes exactly one <line> per call).
  virtual void link(double x1, double y1, double x2, double y2, Rgb c, double w) = 0;
  /// Any other straight segments (ticks, legend samples): pairs of points.
  virtual void segments(const std::vector<Point2>& pts, Rgb c, double w) = 0;
  virtual void polyline(const std::vector<Point2>& pts, Rgb c, double w) = 0;
  virtual void circle(double cx, double cy, double r, Rgb c, bool filled, double w) = 0;
  virtual void rect(double x, double y, double w, double h, Rgb stroke, double sw) = 0;
  /// Text with its baseline at y; size is the cap height in pixels (roughly).
  virtual void text(double x, double y, const std::string& s, double size, Anchor a, Rgb c) = 0;
  /// Width of `s` in pixels at `size`; at most kCharWidth * size per character.
  virtual double text_width(const std::string& s, double size) const = 0;
  virtual void begin_group(const char* /*name*/) {}
  virtual void end_group() {}
};

// ---------------------------------------------------------------- PNG (OpenCV)

class PngCanvas final : public Canvas {
 public:
  PngCanvas(int w, int h) : img_(h, w, CV_8UC3, cv::Scalar(255, 255, 255)) {}

  void link(double x1, double y1, double x2, double y2, Rgb c, double w) override {
    cv::line(img_, pt(x1, y1), pt(x2, y2), col(c), thick(w), cv::LINE_AA, kShift);
  }
  void segments(const std::vector<Point2>& p, Rgb c, double w) override {
    for (std::size_t i = 0; i + 1 < p.size(); i += 2) {
      cv::line(img_, pt(p[i].x, p[i].y), pt(p[i + 1].x, p[i + 1].y), col(c), thick(w),
               cv::LINE_AA, kShift);
    }
  }
  void polyline(const std::vector<Point2>& p, Rgb c, double w) override {
    if (p.size() < 2) return;
    std::vector<cv::Point> q;
    q.reserve(p.size());
    for (const auto& v : p) q.push_back(pt(v.x, v.y));
    cv::polylines(img_, q, false, col(c), thick(w), cv::LINE_AA, kShift);
  }
  void circle(double cx, double cy, double r, Rgb c, bool filled, double w) override {
    cv::circle(img_, pt(cx, cy), static_cast<int>(std::lround(r * (1 << kShift))), col(c),
               filled ? cv::FILLED : thick(w), cv::LINE_AA, kShift);
  }
  void rect(double x, double y, double w, double h, Rgb stroke, double sw) override {
    cv::rectangle(img_, pt(x, y), pt(x + w, y + h), col(stroke), thick(sw), cv::LINE_8, kShift);
  }
  void text(double x, double y, const std::string& s, double size, Anchor a, Rgb c) override {
    const int font = cv::FONT_HERSHEY_SIMPLEX;
    const double scale = size / 22.0;  // Hershey simplex caps are ~22 px high at scale 1
    const int th = text_thickness(size);
    int baseline = 0;
    const cv::Size ts = cv::getTextSize(s, font, scale, th, &baseline);
    double x0 = x;
    if (a == Anchor::Middle) x0 -= ts.width / 2.0;
    if (a == Anchor::End) x0 -= ts.width;
    cv::putText(img_, s, cv::Point(static_cast<int>(std::lround(x0)), static_cast<int>(std::lround(y))),
                font, scale, col(c), th, cv::LINE_AA);
  }

  double text_width(const std::string& s, double size) const override {
    int baseline = 0;
    return cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, size / 22.0, text_thickness(size), &baseline)
        .width;
  }

  std::string encode() const {
    std::vector<std::uint8_t> buf;
    if (!cv::imencode(".png", img_, buf)) throw std::runtime_error("PNG encoding failed");
    return std::string(buf.begin(), buf.end());
  }

 private:
  static constexpr int kShift = 4;  // sub-pixel precision of OpenCV drawing (1/16 px)
  static cv::Point pt(double x, double y) {
    // OpenCV's pixel centres are at integer coordinates; ours at +0.5 (like SVG).
    return cv::Point(static_cast<int>(std::lround((x - 0.5) * (1 << kShift))),
                     static_cast<int>(std::lround((y - 0.5) * (1 << kShift))));
  }
  static cv::Scalar col(Rgb c) { return cv::Scalar(c.b, c.g, c.r); }
  static int thick(double w) { return std::max(1, static_cast<int>(std::lround(w))); }
  static int text_thickness(double size) {
    return std::max(1, static_cast<int>(std::lround(size / 12.0)));
  }
  cv::Mat img_;
};

// ---------------------------------------------------------------- SVG (text)

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

std::string colour(Rgb c) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", c.r, c.g, c.b);
  return buf;
}

std::string xml_escape(const std::string& s) {
  std::string o;
  for (const char ch : s) {
    switch (ch) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&apos;"; break;
      default:
        // Drop control characters, which XML 1.0 does not allow.
        if (static_cast<unsigned char>(ch) >= 0x20 || ch == '\t') o += ch;
    }
  }
  return o;
}

class SvgCanvas final : public Canvas {
 public:
  SvgCanvas(int w, int h) {
    o_ << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
       << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h
       << "\" viewBox=\"0 0 " << w << ' ' << h << "\">\n"
       << "<rect x=\"0\" y=\"0\" width=\"" << w << "\" height=\"" << h << "\" fill=\"#ffffff\"/>\n";
  }
  void link(double x1, double y1, double x2, double y2, Rgb c, double w) override {
    o_ << "<line x1=\"" << num(x1) << "\" y1=\"" << num(y1) << "\" x2=\"" << num(x2) << "\" y2=\""
       << num(y2) << "\" stroke=\"" << colour(c) << "\" stroke-width=\"" << num(w) << "\"/>\n";
  }
  void segments(const std::vector<Point2>& p, Rgb c, double w) override {
    if (p.size() < 2) return;
    o_ << "<path d=\"";
    for (std::size_t i = 0; i + 1 < p.size(); i += 2) {
      o_ << 'M' << num(p[i].x) << ' ' << num(p[i].y) << 'L' << num(p[i + 1].x) << ' '
         << num(p[i + 1].y);
    }
    o_ << "\" fill=\"none\" stroke=\"" << colour(c) << "\" stroke-width=\"" << num(w) << "\"/>\n";
  }
  void polyline(const std::vector<Point2>& p, Rgb c, double w) override {
    if (p.size() < 2) return;
    o_ << "<polyline fill=\"none\" stroke=\"" << colour(c) << "\" stroke-width=\"" << num(w)
       << "\" stroke-linejoin=\"round\" points=\"";
    for (std::size_t i = 0; i < p.size(); ++i) {
      o_ << (i == 0 ? "" : " ") << num(p[i].x) << ',' << num(p[i].y);
    }
    o_ << "\"/>\n";
  }
  void circle(double cx, double cy, double r, Rgb c, bool filled, double w) override {
    o_ << "<circle cx=\"" << num(cx) << "\" cy=\"" << num(cy) << "\" r=\"" << num(r) << "\"";
    if (filled) {
      o_ << " fill=\"" << colour(c) << "\"/>\n";
    } else {
      o_ << " fill=\"none\" stroke=\"" << colour(c) << "\" stroke-width=\"" << num(w) << "\"/>\n";
    }
  }
  void rect(double x, double y, double w, double h, Rgb stroke, double sw) override {
    o_ << "<rect x=\"" << num(x) << "\" y=\"" << num(y) << "\" width=\"" << num(w) << "\" height=\""
       << num(h) << "\" fill=\"none\" stroke=\"" << colour(stroke) << "\" stroke-width=\""
       << num(sw) << "\"/>\n";
  }
  void text(double x, double y, const std::string& s, double size, Anchor a, Rgb c) override {
    const char* anchor = a == Anchor::Start ? "start" : (a == Anchor::Middle ? "middle" : "end");
    // SVG font-size is the em size; caps are about 0.7 em.
    o_ << "<text x=\"" << num(x) << "\" y=\"" << num(y) << "\" font-family=\"sans-serif\" font-size=\""
       << num(size / 0.7) << "\" text-anchor=\"" << anchor << "\" fill=\"" << colour(c) << "\">"
       << xml_escape(s) << "</text>\n";
  }
  double text_width(const std::string& s, double size) const override {
    return 0.55 * (size / 0.7) * static_cast<double>(s.size());
  }
  void begin_group(const char* name) override { o_ << "<g class=\"" << name << "\">\n"; }
  void end_group() override { o_ << "</g>\n"; }

  std::string finish() {
    o_ << "</svg>\n";
    return o_.str();
  }

 private:
  std::ostringstream o_;
};

/// Another canvas moved by (dx, dy): one panel of a sheet, drawn by the same code as a
/// plot of its own.
class OffsetCanvas final : public Canvas {
 public:
  OffsetCanvas(Canvas& inner, double dx, double dy) : c_(inner), dx_(dx), dy_(dy) {}
  void link(double x1, double y1, double x2, double y2, Rgb c, double w) override {
    c_.link(x1 + dx_, y1 + dy_, x2 + dx_, y2 + dy_, c, w);
  }
  void segments(const std::vector<Point2>& p, Rgb c, double w) override { c_.segments(moved(p), c, w); }
  void polyline(const std::vector<Point2>& p, Rgb c, double w) override { c_.polyline(moved(p), c, w); }
  void circle(double cx, double cy, double r, Rgb c, bool filled, double w) override {
    c_.circle(cx + dx_, cy + dy_, r, c, filled, w);
  }
  void rect(double x, double y, double w, double h, Rgb stroke, double sw) override {
    c_.rect(x + dx_, y + dy_, w, h, stroke, sw);
  }
  void text(double x, double y, const std::string& s, double size, Anchor a, Rgb c) override {
    c_.text(x + dx_, y + dy_, s, size, a, c);
  }
  double text_width(const std::string& s, double size) const override { return c_.text_width(s, size); }
  void begin_group(const char* name) override { c_.begin_group(name); }
  void end_group() override { c_.end_group(); }

 private:
  std::vector<Point2> moved(std::vector<Point2> p) const {
    for (auto& q : p) q = {q.x + dx_, q.y + dy_};
    return p;
  }
  Canvas& c_;
  double dx_, dy_;
};

// ---------------------------------------------------------------- layout and drawing

struct Bounds {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -std::numeric_limits<double>::infinity();
  double y0 = std::numeric_limits<double>::infinity(), y1 = -std::numeric_limits<double>::infinity();
  void add(double x, double y) {
    x0 = std::min(x0, x);
    x1 = std::max(x1, x);
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  }
  [[nodiscard]] bool empty() const { return !(x0 <= x1); }
};

Bounds map_bounds(const MapData& m) {
  Bounds b;
  for (const auto& e : m.experiences) b.add(e.x, e.y);
  for (const auto& p : m.trajectory) b.add(p.x, p.y);
  return b;
}

Bounds truth_bounds(const std::vector<Pose2>& t) {
  Bounds b;
  for (const auto& p : t) b.add(p.x, p.y);
  return b;
}

// The oblique view of the pose cells (oblique_cell_point).
constexpr double kObliqueTurn = 30.0 * 3.14159265358979323846 / 180.0;
constexpr double kObliqueTilt = 30.0 * 3.14159265358979323846 / 180.0;

constexpr int kMarginLeft = 72;
constexpr int kMarginRight = 20;
constexpr int kMarginBottom = 52;
constexpr int kPanelGap = 40;

/// Ranges (with margins) and a common scale for the given bounds in the given areas.
void fit(std::vector<PanelLayout*> panels, const std::vector<Bounds>& bounds, double margin) {
  double ppm = std::numeric_limits<double>::infinity();
  std::vector<double> cx(panels.size()), cy(panels.size());
  for (std::size_t k = 0; k < panels.size(); ++k) {
    Bounds b = bounds[k];
    if (b.empty()) b = Bounds{0.0, 1.0, 0.0, 1.0};
    double rx = b.x1 - b.x0, ry = b.y1 - b.y0;
    const double span = std::max({rx, ry, 1e-9});
    // A degenerate (point or line) map still gets a visible range.
    if (rx < 1e-3 * span || rx <= 0) rx = std::max(span, 1.0) * 0.5;
    if (ry < 1e-3 * span || ry <= 0) ry = std::max(span, 1.0) * 0.5;
    rx *= 1.0 + 2.0 * margin;
    ry *= 1.0 + 2.0 * margin;
    cx[k] = 0.5 * (b.x0 + b.x1);
    cy[k] = 0.5 * (b.y0 + b.y1);
    ppm = std::min({ppm, panels[k]->width / rx, panels[k]->height / ry});
  }
  for (std::size_t k = 0; k < panels.size(); ++k) {
    PanelLayout& p = *panels[k];
    p.pixels_per_metre = ppm;
    const double wx = p.width / ppm, wy = p.height / ppm;
    p.x_min = cx[k] - 0.5 * wx;
    p.x_max = cx[k] + 0.5 * wx;
    p.y_min = cy[k] - 0.5 * wy;
    p.y_max = cy[k] + 0.5 * wy;
  }
}

std::string tick_label(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  if (std::fabs(v) < step * 1e-6) v = 0.0;  // no "-0"
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

void draw_axes(Canvas& c, const PanelLayout& p, const std::string& unit) {
  c.begin_group("axes");
  c.rect(p.left, p.top, p.width, p.height, kBlack, 1.0);
  const double font = 11.0;
  std::vector<Point2> ticks;
  const double sx = nice_tick_step(p.x_max - p.x_min);
  for (double v = std::ceil(p.x_min / sx) * sx; v <= p.x_max + 1e-9 * sx; v += sx) {
    const double x = p.px(v);
    ticks.push_back({x, static_cast<double>(p.top + p.height)});
    ticks.push_back({x, p.top + p.height + 5.0});
    c.text(x, p.top + p.height + 20.0, tick_label(v, sx), font, Anchor::Middle, kBlack);
  }
  const double sy = nice_tick_step(p.y_max - p.y_min);
  for (double v = std::ceil(p.y_min / sy) * sy; v <= p.y_max + 1e-9 * sy; v += sy) {
    const double y = p.py(v);
    ticks.push_back({static_cast<double>(p.left), y});
    ticks.push_back({p.left - 5.0, y});
    c.text(p.left - 8.0, y + font / 2.0, tick_label(v, sy), font, Anchor::End, kBlack);
  }
  c.segments(ticks, kBlack, 1.0);
  c.text(p.left + p.width / 2.0, p.top + p.height + 42.0, "x (" + unit + ")", 12.0, Anchor::Middle, kBlack);
  // Left-aligned in the margin, so that a longer unit ("cells") still fits.
  c.text(std::max(4.0, p.left - 60.0), p.top - 6.0, "y (" + unit + ")", 12.0, Anchor::Start, kBlack);
  c.end_group();
}

/// The corners of the cells' box, projected: bit 0 is x, bit 1 y, bit 2 the heading.
std::vector<Point2> cell_box_corners(const CellBox& b) {
  std::vector<Point2> corners;
  for (int i = 0; i < 8; ++i) {
    corners.push_back(oblique_cell_point(b, (i & 1) ? b.dim_xy : 0, (i & 2) ? b.dim_xy : 0, (i & 4) ? b.dim_th : 0));
  }
  return corners;
}

/// The pose cells' box in place of the axes: its twelve edges, and scales along the
/// edges of its outline nearest the viewer: x and y at the bottom, the heading on the
/// left (in degrees, as its cells stand for a whole turn).
void draw_cell_box(Canvas& c, const PanelLayout& p, const CellBox& b) {
  c.begin_group("axes");
  const std::vector<Point2> k = cell_box_corners(b);
  std::vector<Point2> edges;
  for (int i = 0; i < 8; ++i) {
    for (int bit : {1, 2, 4}) {
      if (i & bit) continue;
      edges.push_back({p.px(k[i].x), p.py(k[i].y)});
      edges.push_back({p.px(k[i | bit].x), p.py(k[i | bit].y)});
    }
  }
  c.segments(edges, kGrey, 1.0);
  const double font = 11.0, dim = b.dim_xy;
  std::vector<Point2> ticks;
  // A tick at the cell point `at`, pointing (dx, dy) pixels away from the box, and its label beyond it.
  auto tick = [&](Point2 at, double dx, double dy, const std::string& label, Anchor a) {
    const double x = p.px(at.x), y = p.py(at.y);
    ticks.push_back({x, y});
    ticks.push_back({x + dx, y + dy});
    c.text(x + 2.2 * dx, y + 2.2 * dy + font / 3.0, label, font, a, kBlack);
  };
  const double step = nice_tick_step(dim, 4);
  for (double v = 0.0; v <= dim + 1e-9; v += step) {
    tick(oblique_cell_point(b, v, 0.0, 0.0), 3.0, 5.0, tick_label(v, step), Anchor::Start);
    tick(oblique_cell_point(b, 0.0, v, 0.0), -5.0, 3.0, tick_label(v, step), Anchor::End);
  }
  // From 90: the corner's 0 is y's last label.
  for (double deg = 90.0; deg <= 360.0 + 1e-9; deg += 90.0) {
    tick(oblique_cell_point(b, 0.0, dim, deg / 360.0 * b.dim_th), -6.0, 0.0, tick_label(deg, 90.0), Anchor::End);
  }
  c.segments(ticks, kBlack, 1.0);
  const Point2 x_name = oblique_cell_point(b, 0.5 * dim, 0.0, 0.0), y_name = oblique_cell_point(b, 0.0, 0.5 * dim, 0.0);
  const Point2 th_name = oblique_cell_point(b, 0.0, dim, b.dim_th);
  c.text(p.px(x_name.x) + 24.0, p.py(x_name.y) + 38.0, "x (cells)", 12.0, Anchor::Start, kBlack);
  c.text(p.px(y_name.x) - 34.0, p.py(y_name.y) + 32.0, "y (cells)", 12.0, Anchor::End, kBlack);
  c.text(p.px(th_name.x), p.py(th_name.y) - 12.0, "heading (deg)", 12.0, Anchor::Middle, kBlack);
  c.end_group();
}

std::vector<Point2> to_pixels(const PanelLayout& p, const std::vector<Pose2>& poses) {
  std::vector<Point2> out;
  out.reserve(poses.size());
  for (const auto& q : poses) out.push_back({p.px(q.x), p.py(q.y)});
  return out;
}

/// A closed diamond of half-diagonal r round (x, y), in pixels.
std::vector<Point2> diamond(double x, double y, double r) {
  return {{x, y - r}, {x + r, y}, {x, y + r}, {x - r, y}, {x, y - r}};
}

void draw_markers(Canvas& c, const PanelLayout& p, Point2 start, Point2 end) {
  c.begin_group("markers");
  c.circle(p.px(start.x), p.py(start.y), 5.0, kBlack, true, 0.0);
  c.circle(p.px(end.x), p.py(end.y), 6.0, kBlack, false, 2.0);
  c.end_group();
}

/// Colours of the robots of a map: one colour when there is a single robot.
class RobotColours {
 public:
  explicit RobotColours(const MapData& m) {
    for (const auto& e : m.experiences) ids_.insert(e.robot);
  }
  [[nodiscard]] bool multi() const { return ids_.size() > 1; }
  [[nodiscard]] const std::set<std::int64_t>& ids() const { return ids_; }
  [[nodiscard]] Rgb operator()(std::int64_t robot) const {
    if (!multi()) return kRobot[0];
    const auto it = ids_.find(robot);
    const auto idx = static_cast<std::size_t>(std::distance(ids_.begin(), it));
    return kRobot[idx % kRobotColours];
  }

 private:
  std::set<std::int64_t> ids_;
};

struct LegendEntry {
  enum Kind { Line, Filled, Open, Diamond } kind;
  Rgb colour;
  std::string label;
};

constexpr double kLegendFont = 11.0;
constexpr double kLegendSample = 26.0;  // sample width incl. its gap to the text
constexpr double kLegendGap = 16.0;     // between entries
constexpr double kLegendRow = 20.0;     // row height
constexpr double kTitleRow = 30.0;

std::vector<LegendEntry> legend_entries(const PlotScene& scene, const PlotOptions& options) {
  const RobotColours colours(scene.map);
  std::vector<LegendEntry> legend;
  if (colours.multi()) {
    for (const auto r : colours.ids()) {
      legend.push_back({LegendEntry::Line, colours(r), "robot " + std::to_string(r)});
    }
  } else {
    legend.push_back({LegendEntry::Line, kRobot[0], "experience map"});
  }
  if (scene.has_truth) {
    legend.push_back({LegendEntry::Line, kTruth,
                      options.truth_layout == TruthLayout::SideBySide
                          ? "ground truth (right panel)"
                          : "ground truth (SE(2)-aligned)"});
  }
  legend.push_back({LegendEntry::Filled, kBlack, "start"});
  legend.push_back({LegendEntry::Open, kBlack, "end"});
  if (!scene.marks.empty()) legend.push_back({LegendEntry::Diamond, kMark, scene.mark_label});
  return legend;
}

/// Greedy packing of the entries into rows no wider than `avail`, using `width`.
template <typename WidthFn>
std::vector<std::vector<std::size_t>> legend_rows(const std::vector<LegendEntry>& entries,
                                                  double avail, WidthFn width) {
  std::vector<std::vector<std::size_t>> rows(1);
  double used = 0.0;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const double w = kLegendSample + width(entries[i].label) + kLegendGap;
    if (!rows.back().empty() && used + w > avail) {
      rows.emplace_back();
      used = 0.0;
    }
    rows.back().push_back(i);
    used += w;
  }
  return rows;
}

double legend_avail(const PlotOptions& options) {
  return options.width - kMarginLeft - kMarginRight;
}

/// Conservative row count (the same for both back ends), used by the layout.
std::size_t legend_row_count(const PlotScene& scene, const PlotOptions& options) {
  return legend_rows(legend_entries(scene, options), legend_avail(options), [](const std::string& s) {
           return kCharWidth * kLegendFont * static_cast<double>(s.size());
         }).size();
}

int top_band(const PlotScene& scene, const PlotOptions& options) {
  const double title = options.title.empty() ? 8.0 : kTitleRow;
  return static_cast<int>(std::ceil(title + kLegendRow * static_cast<double>(legend_row_count(scene, options)) + 22.0));
}

void draw_legend(Canvas& c, const PlotScene& scene, const PlotOptions& options, double y0) {
  const auto entries = legend_entries(scene, options);
  // Rows from the conservative estimate, so the legend fits the band compute_layout made.
  const auto rows = legend_rows(entries, legend_avail(options), [](const std::string& s) {
    return kCharWidth * kLegendFont * static_cast<double>(s.size());
  });
  c.begin_group("legend");
  double y = y0;
  for (const auto& row : rows) {
    // Right-aligned, laid out right to left with the canvas's real text widths.
    double x = options.width - kMarginRight;
    for (auto it = row.rbegin(); it != row.rend(); ++it) {
      const LegendEntry& e = entries[*it];
      const double tx = x - c.text_width(e.label, kLegendFont);
      c.text(tx, y + 4.0, e.label, kLegendFont, Anchor::Start, kBlack);
      const double sx = tx - kLegendSample;
      switch (e.kind) {
        case LegendEntry::Line: c.segments({{sx, y}, {sx + 20.0, y}}, e.colour, 2.0); break;
        case LegendEntry::Filled: c.circle(sx + 10.0, y, 5.0, e.colour, true, 0.0); break;
        case LegendEntry::Open: c.circle(sx + 10.0, y, 5.0, e.colour, false, 2.0); break;
        case LegendEntry::Diamond: c.polyline(diamond(sx + 10.0, y, 6.0), e.colour, 2.0); break;
      }
      x = sx - kLegendGap;
    }
    y += kLegendRow;
  }
  c.end_group();
}

void draw(Canvas& c, const PlotScene& scene, const PlotOptions& options) {
  const PlotLayout L = compute_layout(scene, options);
  const PanelLayout& P = L.map;
  const MapData& m = scene.map;
  const RobotColours robot_colour(m);

  if (scene.cell_box) {
    draw_cell_box(c, P, *scene.cell_box);
  } else {
    draw_axes(c, P, options.unit);
  }
  if (L.truth_panel) draw_axes(c, *L.truth_panel, "m");

  // Ground truth under the map (overlay), or in its own panel.
  if (scene.has_truth && !scene.truth.empty()) {
    const PanelLayout& T = L.truth_panel ? *L.truth_panel : P;
    c.begin_group("truth");
    c.polyline(to_pixels(T, scene.truth), kTruth, 1.5);
    c.end_group();
    if (L.truth_panel) {
      draw_markers(c, T, {scene.truth.front().x, scene.truth.front().y},
                   {scene.truth.back().x, scene.truth.back().y});
    }
  }

  const auto n = static_cast<std::int64_t>(m.experiences.size());
  c.begin_group("links");
  for (const auto& l : m.links) {
    if (l.from < 0 || l.to < 0 || l.from >= n || l.to >= n) continue;
    const auto& a = m.experiences[static_cast<std::size_t>(l.from)];
    const auto& b = m.experiences[static_cast<std::size_t>(l.to)];
    c.link(P.px(a.x), P.py(a.y), P.px(b.x), P.py(b.y), robot_colour(a.robot), 1.0);
  }
  c.end_group();
  c.begin_group("experiences");
  for (const auto& e : m.experiences) {
    c.circle(P.px(e.x), P.py(e.y), 1.6, darker(robot_colour(e.robot)), true, 0.0);
  }
  c.end_group();

  // Start: the first experience (earliest created; id order breaks ties). End: the last
  // trajectory pose, else the last created experience.
  if (!m.experiences.empty() || !m.trajectory.empty()) {
    Point2 start, end;
    if (!m.experiences.empty()) {
      const auto earlier = [](const Experience& a, const Experience& b) {
        return a.t < b.t || (a.t == b.t && a.id < b.id);
      };
      const auto first = std::min_element(m.experiences.begin(), m.experiences.end(), earlier);
      const auto last = std::max_element(m.experiences.begin(), m.experiences.end(), earlier);
      start = {first->x, first->y};
      end = {last->x, last->y};
    } else {
      start = {m.trajectory.front().x, m.trajectory.front().y};
    }
    if (!m.trajectory.empty()) end = {m.trajectory.back().x, m.trajectory.back().y};
    draw_markers(c, P, start, end);
  }
  if (!scene.marks.empty()) {
    c.begin_group("marks");
    for (const auto& place : scene.marks) c.polyline(diamond(P.px(place.x), P.py(place.y), 9.0), kMark, 2.0);
    c.end_group();
  }

  // Title and legend in the top band; a title too long for the width is set smaller.
  double y = 14.0;
  if (!options.title.empty()) {
    const double fit = (L.width - 2.0 * kMarginRight) / (kCharWidth * static_cast<double>(options.title.size()));
    c.text(L.width / 2.0, 22.0, options.title, std::min(15.0, fit), Anchor::Middle, kBlack);
    y = kTitleRow + 8.0;
  }
  draw_legend(c, scene, options, y);
  if (L.truth_panel) {
    c.text(P.left + P.width / 2.0, P.top - 6.0, "experience map", 12.0, Anchor::Middle, kGrey);
    const PanelLayout& T = *L.truth_panel;
    c.text(T.left + T.width / 2.0, T.top - 6.0, "ground truth", 12.0, Anchor::Middle, kGrey);
  }
}

constexpr int kSheetPanel = 520;      // default panel size, pixels
constexpr int kSheetTitleBand = 40;

void draw_sheet(Canvas& c, const std::vector<SheetPanel>& panels, const SheetGrid& g,
                const SheetOptions& options) {
  if (!options.title.empty()) c.text(g.width / 2.0, 26.0, options.title, 17.0, Anchor::Middle, kBlack);
  for (std::size_t i = 0; i < panels.size(); ++i) {
    const auto col = static_cast<int>(i) % g.columns, row = static_cast<int>(i) / g.columns;
    OffsetCanvas panel(c, col * g.panel_width, g.top + row * g.panel_height);
    PlotOptions po;
    po.width = g.panel_width;
    po.height = g.panel_height;
    po.title = panels[i].caption;
    po.unit = options.unit;
    c.begin_group("panel");
    draw(panel, panels[i].scene, po);
    c.end_group();
  }
}

std::string lower_ext(const fs::path& p) {
  std::string e = p.extension().string();
  for (auto& ch : e) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return e;
}

/// Renders by the extension of `out` (.png or .svg) and writes the file atomically.
template <typename Png, typename Svg>
void write_picture(const fs::path& out, Png png, Svg svg) {
  const std::string ext = lower_ext(out);
  if (ext != ".png" && ext != ".svg") {
    throw std::invalid_argument("output must end in .png or .svg: " + out.string());
  }
  write_file_atomic(out, ext == ".png" ? png() : svg());
}

}  // namespace

namespace {

void require_cells(const MapData& map) {
  if (map.pc_dim_xy <= 0 || map.pc_dim_th <= 0) {
    throw InputError("the map has no pose-cell positions (plot a map file, map.rsm, for them)");
  }
}

/// A link across a seam of the cells' torus would be drawn right across the picture.
bool wraps(const Experience& a, const Experience& b, double dim, bool heading, double dim_th) {
  const double half = 0.5 * dim;
  if (std::fabs(a.pc_x - b.pc_x) >= half || std::fabs(a.pc_y - b.pc_y) >= half) return true;
  return heading && std::fabs(a.pc_th - b.pc_th) >= 0.5 * dim_th;
}

/// The map's experiences placed by `place`, with the links that wrap left out.
template <typename Place>
MapData cell_view(const MapData& map, bool heading, Place place) {
  require_cells(map);
  MapData cells;
  cells.pc_dim_xy = map.pc_dim_xy;
  cells.pc_dim_th = map.pc_dim_th;
  cells.experiences = map.experiences;
  for (auto& e : cells.experiences) {
    const Point2 at = place(e);
    e.x = at.x;
    e.y = at.y;
    e.th = e.pc_th;
  }
  const auto n = static_cast<std::int64_t>(map.experiences.size());
  for (const auto& l : map.links) {
    if (l.from < 0 || l.to < 0 || l.from >= n || l.to >= n) continue;
    if (!wraps(map.experiences[static_cast<std::size_t>(l.from)], map.experiences[static_cast<std::size_t>(l.to)],
               map.pc_dim_xy, heading, map.pc_dim_th)) {
      cells.links.push_back(l);
    }
  }
  return cells;
}

}  // namespace

MapData pose_cell_view(const MapData& map) {
  return cell_view(map, false, [](const Experience& e) { return Point2{e.pc_x, e.pc_y}; });
}

Point2 oblique_cell_point(const CellBox& box, double x, double y, double th) {
  const double turn = kObliqueTurn, tilt = kObliqueTilt;
  const double z = th * static_cast<double>(box.dim_xy) / static_cast<double>(box.dim_th);
  return Point2{x * std::cos(turn) - y * std::sin(turn),
                (x * std::sin(turn) + y * std::cos(turn)) * std::sin(tilt) + z * std::cos(tilt)};
}

MapData pose_cell_view_3d(const MapData& map) {
  require_cells(map);
  const CellBox box{map.pc_dim_xy, map.pc_dim_th};
  return cell_view(map, true, [&](const Experience& e) { return oblique_cell_point(box, e.pc_x, e.pc_y, e.pc_th); });
}

double PanelLayout::px(double x) const { return left + (x - x_min) * pixels_per_metre; }
double PanelLayout::py(double y) const { return top + height - (y - y_min) * pixels_per_metre; }

double nice_tick_step(double range, int target) {
  if (!(range > 0.0) || !std::isfinite(range)) return 1.0;
  const double raw = range / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  const double nice = f < 1.5 ? 1.0 : (f < 3.5 ? 2.0 : (f < 7.5 ? 5.0 : 10.0));
  return nice * mag;
}

PlotScene make_scene(const MapData& map, const std::optional<std::vector<Pose2>>& truth,
                     const PlotOptions& options) {
  PlotScene s;
  s.map = map;
  if (!truth) return s;
  s.has_truth = true;
  if (options.truth_layout == TruthLayout::SideBySide) {
    s.truth = *truth;
    return s;
  }
  // Overlay: least-squares SE(2) fit of the truth onto the trajectory (the inverse of
  // fitting the trajectory onto the truth, for a rigid fit), then all truth poses moved.
  const TimeMatch m = match_by_time(map.trajectory, *truth, 1e-3);
  if (m.est_index.empty()) {
    throw InputError(map.trajectory.empty()
                         ? std::string("no trajectory to align the ground truth to")
                         : std::string("no trajectory pose matches a ground-truth row by "
                                       "timestamp (within 1 ms)"));
  }
  std::vector<Point2> from, to;
  for (std::size_t k = 0; k < m.est_index.size(); ++k) {
    const auto& g = (*truth)[m.truth_index[k]];
    const auto& e = map.trajectory[m.est_index[k]];
    from.push_back({g.x, g.y});
    to.push_back({e.x, e.y});
  }
  const Transform2 T = align_se2(from, to);
  s.truth.reserve(truth->size());
  for (const auto& g : *truth) s.truth.push_back(T.apply(g));
  return s;
}

PlotLayout compute_layout(const PlotScene& scene, const PlotOptions& options) {
  if (options.width < 200 || options.height < 150) {
    throw std::invalid_argument("plot size must be at least 200 x 150 pixels");
  }
  PlotLayout L;
  L.width = options.width;
  L.height = options.height;
  const int top = top_band(scene, options);
  const int h = L.height - top - kMarginBottom;
  const bool side = scene.has_truth && options.truth_layout == TruthLayout::SideBySide;
  if (side) {
    const int w = (L.width - 2 * kMarginLeft - kMarginRight - kPanelGap) / 2;
    L.map = PanelLayout{kMarginLeft, top, w, h};
    PanelLayout t{2 * kMarginLeft + w + kPanelGap, top, w, h};
    L.truth_panel = t;
    fit({&L.map, &*L.truth_panel}, {map_bounds(scene.map), truth_bounds(scene.truth)},
        options.margin_fraction);
  } else {
    L.map = PanelLayout{kMarginLeft, top, L.width - kMarginLeft - kMarginRight, h};
    Bounds b = map_bounds(scene.map);
    for (const auto& m : scene.marks) b.add(m.x, m.y);
    for (const auto& m : scene.extent) b.add(m.x, m.y);
    if (scene.cell_box) {
      // The whole box, and room below and left of it for its scales.
      const double room = 0.15 * scene.cell_box->dim_xy;
      for (const auto& k : cell_box_corners(*scene.cell_box)) {
        b.add(k.x, k.y);
        b.add(k.x - room, k.y - room);
      }
    }
    if (scene.has_truth) {
      for (const auto& p : scene.truth) b.add(p.x, p.y);
    }
    fit({&L.map}, {b}, options.margin_fraction);
  }
  return L;
}

std::string render_png(const PlotScene& scene, const PlotOptions& options) {
  PngCanvas c(options.width, options.height);
  draw(c, scene, options);
  return c.encode();
}

std::string render_svg(const PlotScene& scene, const PlotOptions& options) {
  SvgCanvas c(options.width, options.height);
  draw(c, scene, options);
  return c.finish();
}

void plot_to_file(const PlotScene& scene, const PlotOptions& options, const fs::path& out) {
  write_picture(out, [&] { return render_png(scene, options); }, [&] { return render_svg(scene, options); });
}

SheetGrid sheet_grid(std::size_t n, const SheetOptions& options) {
  if (n == 0) throw std::invalid_argument("a sheet needs at least one panel");
  SheetGrid g;
  const int count = static_cast<int>(std::min<std::size_t>(n, 1000));
  g.columns = std::min(count, options.columns > 0 ? options.columns : 3);
  g.rows = (count + g.columns - 1) / g.columns;
  g.top = options.title.empty() ? 0 : kSheetTitleBand;
  g.width = options.width > 0 ? options.width : g.columns * kSheetPanel;
  g.height = options.height > 0 ? options.height : g.top + g.rows * kSheetPanel;
  g.panel_width = g.width / g.columns;
  g.panel_height = (g.height - g.top) / g.rows;
  if (g.panel_width < 200 || g.panel_height < 150) {
    throw std::invalid_argument("sheet panels must be at least 200 x 150 pixels (" + std::to_string(g.columns) +
                                " x " + std::to_string(g.rows) + " panels in " + std::to_string(g.width) +
                                " x " + std::to_string(g.height) + ")");
  }
  return g;
}

std::string render_sheet_png(const std::vector<SheetPanel>& panels, const SheetOptions& options) {
  const SheetGrid g = sheet_grid(panels.size(), options);
  PngCanvas c(g.width, g.height);
  draw_sheet(c, panels, g, options);
  return c.encode();
}

std::string render_sheet_svg(const std::vector<SheetPanel>& panels, const SheetOptions& options) {
  const SheetGrid g = sheet_grid(panels.size(), options);
  SvgCanvas c(g.width, g.height);
  draw_sheet(c, panels, g, options);
  return c.finish();
}

void sheet_to_file(const std::vector<SheetPanel>& panels, const SheetOptions& options, const fs::path& out) {
  write_picture(out, [&] { return render_sheet_png(panels, options); },
                [&] { return render_sheet_svg(panels, options); });
}

}  // namespace ratslam::eval
