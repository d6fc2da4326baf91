// ratslam_eval: readers for the replay output directory and the dataset directory
// (formats in docs/formats.md), and an atomic file writer.
//
// Every reader throws InputError on a missing file or a malformed line; the message
// names the file and the 1-based line number, e.g.
//   "/tmp/run/links.csv:7: expected 6 fields, found 5".
// CSV files need a header line; columns are found by name (extra columns are ignored,
// a missing one is an error at line 1). Blank lines are skipped, '\r' is stripped,
// numbers must be finite.
#pragma once

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "ratslam_eval/types.hpp"

namespace ratslam::eval {

/// Bad input data (missing file, malformed line). what() names the file (and line).
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// groundtruth.csv: t,x,y,th.
std::vector<Pose2> read_groundtruth(const std::filesystem::path& file);
/// odometry.csv: t,vtrans,vrot (t strictly increasing).
std::vector<OdometrySample> read_odometry(const std::filesystem::path& file);
/// trajectory.tum: "t x y z qx qy qz qw", space separated, '#' comments allowed.
/// The heading is the yaw of the quaternion.
std::vector<Pose2> read_tum(const std::filesystem::path& file);
/// experiences.csv: id,robot,seq,t,x,y,th,template_id.
std::vector<Experience> read_experiences(const std::filesystem::path& file);
/// links.csv: from,to,d,heading,facing,dt.
std::vector<Link> read_links(const std::filesystem::path& file);
/// loop_closures.csv: t,frame,from,to,to_t.
std::vector<LoopClosure> read_loop_closures(const std::filesystem::path& file);

/// Counts found in summary.json. Any of them may be absent.
struct SummaryCounts {
  std::optional<long long> templates;
  std::optional<long long> experiences;
  std::optional<long long> links;
};
/// Reads summary.json and looks (top level, then one level of nested objects) for
/// integer keys naming templates / experiences / links (e.g. "templates",
/// "num_templates", "n_experiences", "experiences": {"count": N}). Malformed JSON throws
/// InputError with the parser's line/column.
SummaryCounts read_summary_counts(const std::filesystem::path& file);

/// Loads experiences.csv, links.csv and trajectory.tum of a replay output directory
/// (the trajectory is optional: left empty when trajectory.tum does not exist).
/// Checks that link endpoints name existing experiences.
MapData load_map_data(const std::filesystem::path& result_dir);

/// Writes `data` to `file` atomically: a temporary file in the same directory, fsync,
/// rename over the target, fsync of the directory. Throws std::runtime_error naming the
/// file on failure (the temporary file is removed).
void write_file_atomic(const std::filesystem::path& file, std::string_view data);

/// Angle wrapped to (-pi, pi].
double wrap_angle(double a);

}  // namespace ratslam::eval
