// ratslam_eval: `ratslam eval` and `ratslam plot` command lines.
#include "ratslam_eval/cli.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ratslam_eval/evaluate.hpp"
#include "ratslam_eval/io.hpp"
#include "ratslam_eval/plot.hpp"

namespace ratslam::eval {

namespace {

namespace fs = std::filesystem;

constexpr const char* kEvalUsage =
    "usage: ratslam eval RESULT --truth DATASET [--json FILE] [--closure-tolerance M]\n"
    "                    [--revisit-min-travel M] [--revisit-min-time S] [--recall-window M]\n"
    "                    [--rpe-lengths L1,L2,...] [--truth-of ROBOT=DATASET ...]\n"
    "  RESULT   replay output directory (trajectory.tum, experiences.csv, links.csv,\n"
    "           loop_closures.csv, summary.json); without trajectory.tum (a merged map\n"
    "           from `ratslam merge --out-dir`) only its experiences are evaluated;\n"
    "           or a map file (map.rsm, a merged map, a daemon's snapshot map-N.rsm):\n"
    "           its experiences\n"
    "  DATASET  dataset directory (groundtruth.csv; odometry.csv for the odometry baseline)\n"
    "           of the map's own robot\n"
    "  --truth-of ROBOT=DATASET the ground truth of another robot whose experiences are\n"
    "                           in the map (a merged map); may be given for each robot\n"
    "  --json FILE              also write the report as JSON (atomically)\n"
    "  --closure-tolerance M    a closure is correct within M metres (default 1.0)\n"
    "  --revisit-min-travel M   travel before a place counts as revisited (default 5 x tolerance)\n"
    "  --revisit-min-time S     time before a place counts as revisited (default 0)\n"
    "  --recall-window M        travel window around a revisit for a closure (default tolerance)\n"
    "  --rpe-lengths LIST       segment lengths in metres (default 1,2,5,10,20,50,100)\n";

constexpr const char* kPlotUsage =
    "usage: ratslam plot RESULT [--caption TEXT] [--mark X,Y|R:S]... [RESULT ...] -o map.png|map.svg\n"
    "                    [--truth DATASET] [--title TEXT] [--side-by-side] [--columns N] [--pose-cells]\n"
    "                    [--pose-cells-3d] [--width PX] [--height PX]\n"
    "  RESULT   replay output directory (experiences.csv, links.csv, trajectory.tum) or map file;\n"
    "           several RESULTs make a sheet of panels, row by row (a merge step by step)\n"
    "  -o FILE  output picture; the extension chooses PNG or SVG\n"
    "  --caption TEXT    the title of the panel of the RESULT before it\n"
    "  --mark X,Y|R:S    a place to point out in the RESULT before it: a point (map frame,\n"
    "                    metres) or robot R's experience S (as `summary.json` names a merge's)\n"
    "  --columns N       panels per row of a sheet (default up to 3)\n"
    "  --pose-cells      each experience where it was made in its robot's pose cells, (x, y)\n"
    "                    in cells, instead of in the map (map files, or a directory's map.rsm)\n"
    "  --pose-cells-3d   the same with the heading upwards, the cells seen obliquely as a box\n"
    "                    (marks name experiences, R:S, there)\n"
    "  --truth DATASET   draw the ground truth (DATASET/groundtruth.csv, or a CSV file),\n"
    "                    overlaid after SE(2) alignment, or beside the map with --side-by-side\n"
    "  --title TEXT      title above the plot\n"
    "  --width/--height  picture size in pixels (default 800 x 800; a sheet 520 x 520 a panel)\n";

/// Bad command line: reported with the usage, exit 2.
struct UsageError {
  std::string message;
};

/// Splits "--key=value" and hands out values of "--key value".
class Args {
 public:
  Args(int argc, char** argv) {
    for (int i = 1; i < argc; ++i) items_.emplace_back(argv[i] != nullptr ? argv[i] : "");
  }
  [[nodiscard]] bool done() const { return pos_ >= items_.size(); }
  /// Next item; for "--k=v" returns "--k" and keeps "v" as the pending value.
  std::string next() {
    std::string s = items_[pos_++];
    pending_.reset();
    if (s.size() > 2 && s.rfind("--", 0) == 0) {
      const auto eq = s.find('=');
      if (eq != std::string::npos) {
        pending_ = s.substr(eq + 1);
        s.resize(eq);
      }
    }
    return s;
  }
  std::string value(const std::string& opt) {
    std::string v;
    if (pending_) {
      v = *pending_;
      pending_.reset();
    } else {
      if (pos_ >= items_.size()) throw UsageError{opt + " needs a value"};
      v = items_[pos_++];
    }
    if (v.empty() && opt != "--title") throw UsageError{opt + " needs a non-empty value"};
    return v;
  }
  void no_value(const std::string& opt) const {
    if (pending_) throw UsageError{opt + " takes no value"};
  }

 private:
  std::vector<std::string> items_;
  std::size_t pos_ = 0;
  std::optional<std::string> pending_;
};

double parse_number(const std::string& opt, const std::string& v, double min_exclusive,
                    bool allow_equal) {
  double x = 0.0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
  if (v.empty() || r.ec != std::errc{} || r.ptr != v.data() + v.size() || !std::isfinite(x)) {
    throw UsageError{opt + ": not a number: '" + v + "'"};
  }
  if (x < min_exclusive || (!allow_equal && x == min_exclusive)) {
    throw UsageError{opt + ": must be " + (allow_equal ? ">= " : "> ") +
                     std::to_string(min_exclusive) + ", got " + v};
  }
  return x;
}

int parse_int_arg(const std::string& opt, const std::string& v) {
  int x = 0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
  if (v.empty() || r.ec != std::errc{} || r.ptr != v.data() + v.size()) {
    throw UsageError{opt + ": not an integer: '" + v + "'"};
  }
  return x;
}

std::vector<double> parse_lengths(const std::string& opt, const std::string& v) {
  std::vector<double> out;
  std::size_t start = 0;
  while (start <= v.size()) {
    const auto comma = v.find(',', start);
    const std::string item = v.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    out.push_back(parse_number(opt, item, 0.0, false));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

int usage_error(const char* cmd, const char* usage, const std::string& msg) {
  std::cerr << "ratslam " << cmd << ": " << msg << "\n" << usage;
  return 2;
}

int input_error(const char* cmd, const std::string& msg) {
  std::cerr << "ratslam " << cmd << ": error: " << msg << "\n";
  return 1;
}

}  // namespace

int eval_main(int argc, char** argv) { return eval_main_reading_map_files(argc, argv, nullptr); }

int eval_main_reading_map_files(int argc, char** argv, MapFileReader read_map_file) {
  std::optional<std::string> result, truth, json_out;
  EvalOptions opt;
  try {
    Args a(argc, argv);
    while (!a.done()) {
      const std::string s = a.next();
      if (s == "-h" || s == "--help") {
        std::cout << kEvalUsage;
        return 0;
      } else if (s == "--truth") {
        truth = a.value(s);
      } else if (s == "--json") {
        json_out = a.value(s);
      } else if (s == "--closure-tolerance") {
        opt.closures.tolerance = parse_number(s, a.value(s), 0.0, false);
      } else if (s == "--revisit-min-travel") {
        opt.closures.revisit_min_travel = parse_number(s, a.value(s), 0.0, true);
      } else if (s == "--revisit-min-time") {
        opt.closures.revisit_min_time = parse_number(s, a.value(s), 0.0, true);
      } else if (s == "--recall-window") {
        opt.closures.recall_window = parse_number(s, a.value(s), 0.0, true);
      } else if (s == "--rpe-lengths") {
        opt.rpe_lengths = parse_lengths(s, a.value(s));
      } else if (s == "--truth-of") {
        const std::string v = a.value(s);
        const auto eq = v.find('=');
        if (eq == std::string::npos || eq == 0 || eq + 1 == v.size()) {
          throw UsageError{"--truth-of expects ROBOT=DATASET, got '" + v + "'"};
        }
        const int id = parse_int_arg(s, v.substr(0, eq));
        if (id < 0 || id > 65535) throw UsageError{"--truth-of: robot id must be 0..65535, got " + v.substr(0, eq)};
        if (!opt.robot_truths.emplace(id, v.substr(eq + 1)).second) {
          throw UsageError{"--truth-of: robot " + std::to_string(id) + " given twice"};
        }
      } else if (!s.empty() && s[0] == '-') {
        throw UsageError{"unknown option '" + s + "'"};
      } else if (result) {
        throw UsageError{"unexpected argument '" + s + "' (RESULT already given)"};
      } else {
        result = s;
      }
    }
    if (!result) throw UsageError{"missing RESULT (a directory or a map file)"};
    if (!truth) throw UsageError{"missing --truth DATASET"};
    if (json_out && json_out->empty()) throw UsageError{"--json needs a file name"};
  } catch (const UsageError& e) {
    return usage_error("eval", kEvalUsage, e.message);
  }

  try {
    std::error_code ec;
    EvalReport report;
    if (read_map_file && fs::is_regular_file(*result, ec)) {
      MapData map;
      std::int64_t robot = 0;
      long long templates = 0;
      std::string error;
      if (!read_map_file(*result, map, robot, templates, error)) return input_error("eval", error);
      report = evaluate_map(map, *result, robot, templates, *truth, opt);
    } else {
      report = evaluate(*result, *truth, opt);
    }
    std::cout << format_report(report) << std::flush;
    if (json_out) write_file_atomic(*json_out, report_to_json(report));
  } catch (const std::exception& e) {
    return input_error("eval", e.what());
  }
  return 0;
}

int plot_main(int argc, char** argv) { return plot_main_reading_map_files(argc, argv, nullptr); }

namespace {

/// A place to mark: a point of the map frame, or an experience wherever the map has it.
struct PlotMark {
  bool experience = false;
  Point2 at;                       ///< the point
  std::int64_t robot = 0, seq = 0;  ///< the experience
  std::string text;                ///< as given, for errors
};

/// One RESULT of `ratslam plot` and what applies to it.
struct PlotInput {
  std::string result;
  std::string caption;
  std::vector<PlotMark> marks;
};

/// "X,Y" in metres, or "ROBOT:SEQ", an experience.
PlotMark parse_mark(const std::string& opt, const std::string& v) {
  PlotMark m;
  m.text = v;
  if (const auto colon = v.find(':'); colon != std::string::npos) {
    m.experience = true;
    m.robot = parse_int_arg(opt, v.substr(0, colon));
    m.seq = parse_int_arg(opt, v.substr(colon + 1));
    if (m.robot < 0 || m.seq < 0) throw UsageError{opt + ": ROBOT:SEQ must not be negative, got '" + v + "'"};
    return m;
  }
  const auto comma = v.find(',');
  if (comma == std::string::npos) throw UsageError{opt + " expects X,Y (metres) or ROBOT:SEQ, got '" + v + "'"};
  constexpr double kAny = -std::numeric_limits<double>::infinity();
  m.at = Point2{parse_number(opt, v.substr(0, comma), kAny, true), parse_number(opt, v.substr(comma + 1), kAny, true)};
  return m;
}

/// The marks' places in `map` (an experience it does not hold is an input error).
std::vector<Point2> place_marks(const std::vector<PlotMark>& marks, const MapData& map, const std::string& result) {
  std::vector<Point2> places;
  for (const PlotMark& m : marks) {
    if (!m.experience) {
      places.push_back(m.at);
      continue;
    }
    const auto it = std::find_if(map.experiences.begin(), map.experiences.end(),
                                 [&](const Experience& e) { return e.robot == m.robot && e.seq == m.seq; });
    if (it == map.experiences.end()) throw InputError(result + ": --mark " + m.text + ": the map has no such experience");
    places.push_back(Point2{it->x, it->y});
  }
  return places;
}

/// How a map is drawn: in its frame, or in its pose cells (their plane, or seen obliquely).
enum class CellView { None, Plane, Oblique };

/// A replay output directory, or a map file when a reader for them is given. In pose
/// cells, a replay directory is read from its map file.
MapData load_plot_input(std::string result, MapFileReader read_map_file, CellView cells) {
  const bool pose_cells = cells != CellView::None;
  std::error_code ec;
  if (pose_cells && read_map_file && fs::is_regular_file(fs::path(result) / "map.rsm", ec)) {
    result = (fs::path(result) / "map.rsm").string();
  }
  if (read_map_file && fs::is_regular_file(result, ec)) {
    MapData map;
    std::int64_t robot = 0;
    long long templates = 0;
    std::string error;
    if (!read_map_file(result, map, robot, templates, error)) throw InputError(error);
    if (cells == CellView::Oblique) return pose_cell_view_3d(map);
    return pose_cells ? pose_cell_view(map) : map;
  }
  if (!fs::is_directory(result, ec)) {
    throw InputError(result + (read_map_file ? ": neither a directory nor a map file"
                                             : ": not a directory (expected a replay output directory)"));
  }
  if (pose_cells) throw InputError(result + ": no map file (map.rsm) to take the pose cells from");
  return load_map_data(result);
}

/// The scene of one RESULT: in pose cells, the whole of the cells' (x, y) plane, or
/// their box, is shown.
PlotScene input_scene(const MapData& map, const std::optional<std::vector<Pose2>>& truth, const PlotOptions& opt,
                      CellView cells) {
  PlotScene scene = make_scene(map, truth, opt);
  if (cells == CellView::Oblique) {
    scene.cell_box = CellBox{map.pc_dim_xy, map.pc_dim_th};
  } else if (cells == CellView::Plane) {
    const auto size = static_cast<double>(map.pc_dim_xy);
    scene.extent = {{0.0, 0.0}, {size, size}};
  }
  return scene;
}

/// `ratslam plot`'s command line.
struct PlotCommand {
  std::vector<PlotInput> inputs;
  std::optional<std::string> truth, out;
  PlotOptions opt;
  int columns = 0;
  CellView cells = CellView::None;
  bool size_given = false, help = false;
};

/// Throws UsageError.
PlotCommand parse_plot_command(int argc, char** argv) {
  PlotCommand c;
  Args a(argc, argv);
  while (!a.done()) {
    const std::string s = a.next();
    if (s == "-h" || s == "--help") {
      c.help = true;
      return c;
    } else if (s == "-o" || s == "--output") {
      c.out = a.value(s);
    } else if (s == "--truth") {
      c.truth = a.value(s);
    } else if (s == "--title") {
      c.opt.title = a.value(s);
    } else if (s == "--caption" || s == "--mark") {
      if (c.inputs.empty()) throw UsageError{s + " applies to the RESULT before it; none is given yet"};
      if (s == "--caption") {
        c.inputs.back().caption = a.value(s);
      } else {
        c.inputs.back().marks.push_back(parse_mark(s, a.value(s)));
      }
    } else if (s == "--columns") {
      c.columns = parse_int_arg(s, a.value(s));
      if (c.columns < 1 || c.columns > 100) throw UsageError{"--columns: must be 1..100"};
    } else if (s == "--side-by-side") {
      a.no_value(s);
      c.opt.truth_layout = TruthLayout::SideBySide;
    } else if (s == "--pose-cells" || s == "--pose-cells-3d") {
      a.no_value(s);
      if (c.cells != CellView::None) throw UsageError{"give one of --pose-cells and --pose-cells-3d"};
      c.cells = s == "--pose-cells" ? CellView::Plane : CellView::Oblique;
      c.opt.unit = "cells";
    } else if (s == "--width" || s == "--height") {
      (s == "--width" ? c.opt.width : c.opt.height) = parse_int_arg(s, a.value(s));
      c.size_given = true;
    } else if (!s.empty() && s[0] == '-') {
      throw UsageError{"unknown option '" + s + "'"};
    } else {
      c.inputs.push_back(PlotInput{s, {}, {}});
    }
  }
  if (c.inputs.empty()) throw UsageError{"missing RESULT (a directory or a map file)"};
  if (!c.out) throw UsageError{"missing -o FILE (.png or .svg)"};
  std::string ext = fs::path(*c.out).extension().string();
  for (auto& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (ext != ".png" && ext != ".svg") {
    throw UsageError{"-o " + *c.out + ": the file name must end in .png or .svg"};
  }
  if (c.opt.width < 200 || c.opt.height < 150 || c.opt.width > 20000 || c.opt.height > 20000) {
    throw UsageError{"--width/--height: must be 200..20000 x 150..20000 pixels"};
  }
  if (c.cells != CellView::None && c.truth) {
    throw UsageError{"--truth is in metres: it cannot be drawn in pose cells"};
  }
  if (c.cells == CellView::Oblique) {
    for (const PlotInput& in : c.inputs) {
      for (const PlotMark& m : in.marks) {
        if (!m.experience) {
          throw UsageError{"--mark " + m.text + ": in the oblique view of the pose cells a mark names an "
                           "experience, ROBOT:SEQ"};
        }
      }
    }
  }
  if (c.inputs.size() > 1 && c.truth) {
    throw UsageError{"--truth draws one robot's ground truth: it takes one RESULT, not a sheet of " +
                     std::to_string(c.inputs.size())};
  }
  return c;
}

/// One RESULT: one plot. Throws InputError (and std::exception on a failed write).
void plot_one(PlotCommand c, MapFileReader read_map_file) {
  const PlotInput& in = c.inputs.front();
  const MapData map = load_plot_input(in.result, read_map_file, c.cells);
  std::optional<std::vector<Pose2>> gt;
  if (c.truth) {
    std::error_code ec;
    const fs::path tp = fs::is_directory(*c.truth, ec) ? fs::path(*c.truth) / "groundtruth.csv" : fs::path(*c.truth);
    gt = read_groundtruth(tp);
  }
  if (c.opt.title.empty()) c.opt.title = in.caption;
  PlotScene scene = input_scene(map, gt, c.opt, c.cells);
  scene.marks = place_marks(in.marks, map, in.result);
  plot_to_file(scene, c.opt, *c.out);
  std::cout << "wrote " << *c.out << " (" << map.experiences.size() << " experiences, " << map.links.size()
            << " links)\n";
}

/// Several RESULTs: a sheet of panels.
void plot_sheet(const PlotCommand& c, MapFileReader read_map_file) {
  std::vector<SheetPanel> panels;
  for (const PlotInput& in : c.inputs) {
    SheetPanel p;
    p.scene = input_scene(load_plot_input(in.result, read_map_file, c.cells), std::nullopt, c.opt, c.cells);
    p.scene.marks = place_marks(in.marks, p.scene.map, in.result);
    p.caption = in.caption;
    panels.push_back(std::move(p));
  }
  SheetOptions so;
  so.title = c.opt.title;
  so.columns = c.columns;
  so.unit = c.opt.unit;
  if (c.size_given) {
    so.width = c.opt.width;
    so.height = c.opt.height;
  }
  sheet_to_file(panels, so, *c.out);
  const SheetGrid g = sheet_grid(panels.size(), so);
  std::cout << "wrote " << *c.out << " (" << panels.size() << " maps, " << g.columns << " x " << g.rows
            << " panels)\n";
}

}  // namespace

int plot_main_reading_map_files(int argc, char** argv, MapFileReader read_map_file) {
  PlotCommand c;
  try {
    c = parse_plot_command(argc, argv);
  } catch (const UsageError& e) {
    return usage_error("plot", kPlotUsage, e.message);
  }
  if (c.help) {
    std::cout << kPlotUsage;
    return 0;
  }
  try {
    if (c.inputs.size() == 1) {
      plot_one(c, read_map_file);
    } else {
      plot_sheet(c, read_map_file);
    }
  } catch (const std::exception& e) {
    return input_error("plot", e.what());
  }
  return 0;
}

}  // namespace ratslam::eval
