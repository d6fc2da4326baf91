// ratslam_eval: `ratslam eval` and `ratslam plot` command lines.
#include "ratslam_eval/cli.hpp"

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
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
    "usage: ratslam plot RESULT -o map.png|map.svg [--truth DATASET] [--title TEXT]\n"
    "                    [--side-by-side] [--width PX] [--height PX]\n"
    "  RESULT   replay output directory (experiences.csv, links.csv, trajectory.tum)\n"
    "  -o FILE  output picture; the extension chooses PNG or SVG\n"
    "  --truth DATASET   draw the ground truth (DATASET/groundtruth.csv, or a CSV file),\n"
    "                    overlaid after SE(2) alignment, or beside the map with --side-by-side\n"
    "  --title TEXT      title above the plot\n"
    "  --width/--height  picture size in pixels (default 800 x 800)\n";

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

int plot_main(int argc, char** argv) {
  std::optional<std::string> result, truth, out;
  PlotOptions opt;
  try {
    Args a(argc, argv);
    while (!a.done()) {
      const std::string s = a.next();
      if (s == "-h" || s == "--help") {
        std::cout << kPlotUsage;
        return 0;
      } else if (s == "-o" || s == "--output") {
        out = a.value(s);
      } else if (s == "--truth") {
        truth = a.value(s);
      } else if (s == "--title") {
        opt.title = a.value(s);
      } else if (s == "--side-by-side") {
        a.no_value(s);
        opt.truth_layout = TruthLayout::SideBySide;
      } else if (s == "--width") {
        opt.width = parse_int_arg(s, a.value(s));
      } else if (s == "--height") {
        opt.height = parse_int_arg(s, a.value(s));
      } else if (!s.empty() && s[0] == '-') {
        throw UsageError{"unknown option '" + s + "'"};
      } else if (result) {
        throw UsageError{"unexpected argument '" + s + "' (RESULT already given)"};
      } else {
        result = s;
      }
    }
    if (!result) throw UsageError{"missing RESULT (a directory or a map file)"};
    if (!out) throw UsageError{"missing -o FILE (.png or .svg)"};
    std::string ext = fs::path(*out).extension().string();
    for (auto& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (ext != ".png" && ext != ".svg") {
      throw UsageError{"-o " + *out + ": the file name must end in .png or .svg"};
    }
    if (opt.width < 200 || opt.height < 150 || opt.width > 20000 || opt.height > 20000) {
      throw UsageError{"--width/--height: must be 200..20000 x 150..20000 pixels"};
    }
  } catch (const UsageError& e) {
    return usage_error("plot", kPlotUsage, e.message);
  }

  try {
    std::error_code ec;
    if (!fs::is_directory(*result, ec)) {
      throw InputError(*result + ": not a directory (expected a replay output directory)");
    }
    const MapData map = load_map_data(*result);
    std::optional<std::vector<Pose2>> gt;
    if (truth) {
      const fs::path tp = fs::is_directory(*truth, ec) ? fs::path(*truth) / "groundtruth.csv"
                                                       : fs::path(*truth);
      gt = read_groundtruth(tp);
    }
    const PlotScene scene = make_scene(map, gt, opt);
    plot_to_file(scene, opt, *out);
    std::cout << "wrote " << *out << " (" << map.experiences.size() << " experiences, "
              << map.links.size() << " links)\n";
  } catch (const std::exception& e) {
    return input_error("plot", e.what());
  }
  return 0;
}

}  // namespace ratslam::eval
