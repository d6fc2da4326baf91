// ratslam_eval: readers for replay output and dataset files; atomic writer.
#include "ratslam_eval/io.hpp"

#include "ratslam/experience_map.hpp"  // wrap_angle
#include "ratslam_io/files.hpp"


#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>
#include <sstream>
#include <system_error>
#include <unordered_set>

#include <nlohmann/json.hpp>

namespace ratslam::eval {

namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail_at(const fs::path& file, std::size_t line, const std::string& what) {
  throw InputError(file.string() + ":" + std::to_string(line) + ": " + what);
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front())) != 0) {
    s.remove_prefix(1);
  }
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back())) != 0) {
    s.remove_suffix(1);
  }
  return s;
}

std::ifstream open_input(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) {
    throw InputError(file.string() + ": file not found");
  }
  if (fs::is_directory(file, ec)) {
    throw InputError(file.string() + ": is a directory, expected a file");
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    throw InputError(file.string() + ": cannot open: " + std::strerror(errno));
  }
  return in;
}

std::vector<std::string_view> split(std::string_view line, char sep) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t pos = line.find(sep, start);
    if (pos == std::string_view::npos) {
      out.push_back(trim(line.substr(start)));
      break;
    }
    out.push_back(trim(line.substr(start, pos - start)));
    start = pos + 1;
  }
  return out;
}

std::vector<std::string_view> split_ws(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i])) != 0) ++i;
    const std::size_t start = i;
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i])) == 0) ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

double parse_double(std::string_view field, const fs::path& file, std::size_t line,
                    std::string_view column) {
  double v = 0.0;
  std::string_view f = field;
  if (!f.empty() && f.front() == '+') f.remove_prefix(1);
  const auto res = std::from_chars(f.data(), f.data() + f.size(), v);
  if (f.empty() || res.ec != std::errc{} || res.ptr != f.data() + f.size()) {
    fail_at(file, line, "column '" + std::string(column) + "': not a number: '" +
                            std::string(field) + "'");
  }
  if (!std::isfinite(v)) {
    fail_at(file, line, "column '" + std::string(column) + "': not finite: '" +
                            std::string(field) + "'");
  }
  return v;
}

std::int64_t parse_int(std::string_view field, const fs::path& file, std::size_t line,
                       std::string_view column) {
  std::int64_t v = 0;
  std::string_view f = field;
  if (!f.empty() && f.front() == '+') f.remove_prefix(1);
  const auto res = std::from_chars(f.data(), f.data() + f.size(), v);
  if (f.empty() || res.ec != std::errc{} || res.ptr != f.data() + f.size()) {
    fail_at(file, line, "column '" + std::string(column) + "': not an integer: '" +
                            std::string(field) + "'");
  }
  return v;
}

/// A CSV file read row by row, with columns looked up by name in the header.
class CsvReader {
 public:
  CsvReader(const fs::path& file, const std::vector<std::string>& required)
      : file_(file), in_(open_input(file)) {
    std::string line;
    while (std::getline(in_, line)) {
      ++line_no_;
      strip_cr(line);
      if (!trim(line).empty()) break;
    }
    if (trim(line).empty()) {
      throw InputError(file.string() + ": empty file, expected a header line");
    }
    const auto names = split(line, ',');
    n_fields_ = names.size();
    for (const auto& want : required) {
      const auto it = std::find(names.begin(), names.end(), want);
      if (it == names.end()) {
        fail_at(file, line_no_, "header has no column '" + want + "' (header: '" + line + "')");
      }
      index_.push_back(static_cast<std::size_t>(it - names.begin()));
    }
  }

  /// Next non-blank row; false at the end of the file.
  bool next() {
    while (std::getline(in_, current_)) {
      ++line_no_;
      strip_cr(current_);
      if (trim(current_).empty()) continue;
      fields_ = split(current_, ',');
      if (fields_.size() != n_fields_) {
        fail_at(file_, line_no_, "expected " + std::to_string(n_fields_) + " fields, found " +
                                     std::to_string(fields_.size()));
      }
      return true;
    }
    if (in_.bad()) fail_at(file_, line_no_, "read error");
    return false;
  }

  /// `k` indexes the `required` list given to the constructor.
  double num(std::size_t k, std::string_view name) const {
    return parse_double(fields_[index_[k]], file_, line_no_, name);
  }
  std::int64_t integer(std::size_t k, std::string_view name) const {
    return parse_int(fields_[index_[k]], file_, line_no_, name);
  }
  std::size_t line() const { return line_no_; }
  const fs::path& file() const { return file_; }

 private:
  static void strip_cr(std::string& s) {
    if (!s.empty() && s.back() == '\r') s.pop_back();
  }

  fs::path file_;
  std::ifstream in_;
  std::string current_;
  std::vector<std::string_view> fields_;
  std::vector<std::size_t> index_;
  std::size_t n_fields_ = 0;
  std::size_t line_no_ = 0;
};

std::vector<Pose2> read_pose_csv(const fs::path& file) {
  CsvReader r(file, {"t", "x", "y", "th"});
  std::vector<Pose2> out;
  while (r.next()) {
    Pose2 p{r.num(0, "t"), r.num(1, "x"), r.num(2, "y"), r.num(3, "th")};
    if (!out.empty() && !(p.t > out.back().t)) {
      fail_at(file, r.line(), "t is not strictly increasing");
    }
    out.push_back(p);
  }
  return out;
}

/// Case-insensitive "contains".
bool icontains(std::string_view hay, std::string_view needle) {
  auto lower = [](std::string_view s) {
    std::string o(s);
    for (auto& c : o) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return o;
  };
  return lower(hay).find(lower(needle)) != std::string::npos;
}

std::optional<long long> find_count(const nlohmann::json& j, std::string_view what) {
  if (!j.is_object()) return std::nullopt;
  // Exact-ish names first at the top level.
  for (const auto& [key, value] : j.items()) {
    if (value.is_number_integer() && icontains(key, what)) return value.get<long long>();
  }
  for (const auto& [key, value] : j.items()) {
    if (!value.is_object()) continue;
    if (icontains(key, what)) {
      for (const char* sub : {"count", "n", "size", "total"}) {
        if (value.contains(sub) && value[sub].is_number_integer()) {
          return value[sub].get<long long>();
        }
      }
    }
    for (const auto& [k2, v2] : value.items()) {
      if (v2.is_number_integer() && icontains(k2, what)) return v2.get<long long>();
    }
  }
  return std::nullopt;
}

}  // namespace

double wrap_angle(double a) { return ratslam::wrap_angle(a); }

std::vector<Pose2> read_groundtruth(const fs::path& file) { return read_pose_csv(file); }

std::vector<OdometrySample> read_odometry(const fs::path& file) {
  CsvReader r(file, {"t", "vtrans", "vrot"});
  std::vector<OdometrySample> out;
  while (r.next()) {
    OdometrySample s{r.num(0, "t"), r.num(1, "vtrans"), r.num(2, "vrot")};
    if (!out.empty() && !(s.t > out.back().t)) {
      fail_at(file, r.line(), "t is not strictly increasing");
    }
    out.push_back(s);
  }
  return out;
}

std::vector<Pose2> read_tum(const fs::path& file) {
  std::ifstream in = open_input(file);
  std::vector<Pose2> out;
  std::string line;
  std::size_t line_no = 0;
  static const char* const names[] = {"t", "x", "y", "z", "qx", "qy", "qz", "qw"};
  while (std::getline(in, line)) {
    ++line_no;
    const std::string_view l = trim(line);
    if (l.empty() || l.front() == '#') continue;
    const auto f = split_ws(l);
    if (f.size() != 8) {
      fail_at(file, line_no, "expected 8 space-separated fields (t x y z qx qy qz qw), found " +
                                 std::to_string(f.size()));
    }
    double v[8];
    for (std::size_t k = 0; k < 8; ++k) v[k] = parse_double(f[k], file, line_no, names[k]);
    const double qx = v[4], qy = v[5], qz = v[6], qw = v[7];
    const double norm = std::sqrt(qx * qx + qy * qy + qz * qz + qw * qw);
    if (!(norm > 1e-9)) fail_at(file, line_no, "quaternion has zero norm");
    // Yaw (ZYX convention) of the quaternion, written so that it needs no normalisation;
    // equals 2*atan2(qz, qw) for a pure rotation about z.
    const double yaw =
        std::atan2(2.0 * (qw * qz + qx * qy), qw * qw + qx * qx - qy * qy - qz * qz);
    Pose2 p{v[0], v[1], v[2], wrap_angle(yaw)};
    if (!out.empty() && !(p.t > out.back().t)) {
      fail_at(file, line_no, "t is not strictly increasing");
    }
    out.push_back(p);
  }
  if (in.bad()) fail_at(file, line_no, "read error");
  return out;
}

std::vector<Experience> read_experiences(const fs::path& file) {
  CsvReader r(file, {"id", "robot", "seq", "t", "x", "y", "th", "template_id"});
  std::vector<Experience> out;
  while (r.next()) {
    Experience e;
    e.id = r.integer(0, "id");
    e.robot = r.integer(1, "robot");
    e.seq = r.integer(2, "seq");
    e.t = r.num(3, "t");
    e.x = r.num(4, "x");
    e.y = r.num(5, "y");
    e.th = r.num(6, "th");
    e.template_id = r.integer(7, "template_id");
    if (e.id != static_cast<std::int64_t>(out.size())) {
      fail_at(file, r.line(), "id " + std::to_string(e.id) + " out of order, expected " +
                                  std::to_string(out.size()) + " (ids are dense, 0-based)");
    }
    out.push_back(e);
  }
  return out;
}

namespace {
std::vector<Link> read_links_lines(const fs::path& file, std::vector<std::size_t>* lines) {
  CsvReader r(file, {"from", "to", "d", "heading", "facing", "dt"});
  std::vector<Link> out;
  while (r.next()) {
    if (lines != nullptr) lines->push_back(r.line());
    Link l;
    l.from = r.integer(0, "from");
    l.to = r.integer(1, "to");
    l.d = r.num(2, "d");
    l.heading = r.num(3, "heading");
    l.facing = r.num(4, "facing");
    l.dt = r.num(5, "dt");
    if (l.from < 0 || l.to < 0) fail_at(file, r.line(), "negative experience id");
    out.push_back(l);
  }
  return out;
}
}  // namespace

std::vector<Link> read_links(const fs::path& file) { return read_links_lines(file, nullptr); }

std::vector<LoopClosure> read_loop_closures(const fs::path& file) {
  CsvReader r(file, {"t", "frame", "from", "to", "to_t"});
  std::vector<LoopClosure> out;
  while (r.next()) {
    LoopClosure c;
    c.t = r.num(0, "t");
    c.frame = r.integer(1, "frame");
    c.from = r.integer(2, "from");
    c.to = r.integer(3, "to");
    c.to_t = r.num(4, "to_t");
    out.push_back(c);
  }
  return out;
}

SummaryCounts read_summary_counts(const fs::path& file) {
  std::ifstream in = open_input(file);
  std::stringstream ss;
  ss << in.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ss.str());
  } catch (const nlohmann::json::parse_error& e) {
    // The parser's message carries "at line L, column C".
    throw InputError(file.string() + ": malformed JSON: " + e.what());
  }
  SummaryCounts c;
  c.templates = find_count(j, "template");
  c.experiences = find_count(j, "experience");
  c.links = find_count(j, "link");
  return c;
}

MapData load_map_data(const fs::path& result_dir) {
  MapData m;
  m.experiences = read_experiences(result_dir / "experiences.csv");
  std::vector<std::size_t> lines;
  m.links = read_links_lines(result_dir / "links.csv", &lines);
  const auto n = static_cast<std::int64_t>(m.experiences.size());
  for (std::size_t i = 0; i < m.links.size(); ++i) {
    if (m.links[i].from >= n || m.links[i].to >= n) {
      fail_at(result_dir / "links.csv", lines[i],
              "link " + std::to_string(m.links[i].from) + " -> " + std::to_string(m.links[i].to) +
                  " names an experience that does not exist (experiences.csv has " +
                  std::to_string(n) + ")");
    }
  }
  std::error_code ec;
  if (fs::exists(result_dir / "trajectory.tum", ec)) {
    m.trajectory = read_tum(result_dir / "trajectory.tum");
  }
  return m;
}

void write_file_atomic(const fs::path& file, std::string_view data) {
  // One implementation for the project (ratslam_io); this wrapper only turns
  // its error into the exception the evaluation code reports.
  std::string error;
  if (!io::write_file_atomic(file.string(), data, error)) throw std::runtime_error(error);
}

}  // namespace ratslam::eval
