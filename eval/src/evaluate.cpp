// ratslam_eval: evaluate(), the readable table and the JSON report.
#include "ratslam_eval/evaluate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "ratslam_eval/io.hpp"

namespace ratslam::eval {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

json opt_json(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

json stats_json(const AteResult& a) {
  return json{{"n", a.position.n},
              {"rmse", a.position.rmse},
              {"mean", a.position.mean},
              {"median", a.position.median},
              {"max", a.position.max},
              {"heading_rmse_deg", a.heading_rmse * kRadToDeg},
              {"transform",
               {{"theta_deg", a.transform.theta * kRadToDeg},
                {"scale", a.transform.scale},
                {"tx", a.transform.tx},
                {"ty", a.transform.ty}}}};
}

json rpe_json(const RpeResult& r) {
  json per = json::array();
  for (const auto& s : r.per_length) {
    per.push_back(json{{"length", s.length},
                       {"segments", s.segments},
                       {"trans_error_per_m", s.segments > 0 ? json(s.trans_per_m) : json(nullptr)},
                       {"rot_error_deg_per_m",
                        s.segments > 0 ? json(s.rot_per_m * kRadToDeg) : json(nullptr)}});
  }
  return json{{"segments", r.segments},
              {"trans_error_per_m", r.segments > 0 ? json(r.trans_per_m) : json(nullptr)},
              {"rot_error_deg_per_m", r.segments > 0 ? json(r.rot_per_m * kRadToDeg) : json(nullptr)},
              {"per_length", per}};
}

json trajectory_json(const TrajectoryEval& t) {
  return json{{"poses", t.poses},
              {"matched", t.matched},
              {"max_abs_dt", t.max_abs_dt},
              {"ate_se2", stats_json(t.ate_se2)},
              {"ate_sim2", stats_json(t.ate_sim2)},
              {"rpe", rpe_json(t.rpe)},
              {"rpe_sim2", rpe_json(t.rpe_sim2)}};
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string fmt_opt(const std::optional<double>& v, const char* f = "%.3f") {
  return v ? fmt(f, *v) : std::string("n/a");
}

void ate_row(std::ostringstream& o, const char* name, const AteResult& a, bool show_scale) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "  %-16s %7zu %9.4f %9.4f %9.4f %9.4f %9.3f %9s\n", name,
                a.position.n, a.position.rmse, a.position.mean, a.position.median, a.position.max,
                a.heading_rmse * kRadToDeg,
                show_scale ? fmt("%.4f", a.transform.scale).c_str() : "-");
  o << buf;
}

void experience_section(std::ostringstream& o, const ExperienceEval& e) {
  char buf[256];
  o << "\nMap over its experiences (each against its robot's ground truth when it was made;"
       " one SE(2) alignment; the Sim(2) columns with a scale too)\n";
  std::snprintf(buf, sizeof buf, "  %-16s %11s %9s %9s %12s %14s %7s\n", "robot", "experiences", "matched", "rmse",
                "rmse alone", "alone Sim(2)", "scale");
  o << buf;
  for (const auto& r : e.robots) {
    if (r.has_truth) {
      std::snprintf(buf, sizeof buf, "  %-16lld %11zu %9zu %9.4f %12.4f %14.4f %7.4f\n",
                    static_cast<long long>(r.robot), r.experiences, r.matched, r.rmse, r.rmse_own, r.rmse_own_sim2,
                    r.scale_own);
    } else {
      std::snprintf(buf, sizeof buf, "  %-16lld %11zu %9s %9s  (no truth: --truth-of %lld=DATASET)\n",
                    static_cast<long long>(r.robot), r.experiences, "-", "-", static_cast<long long>(r.robot));
    }
    o << buf;
  }
  std::snprintf(buf, sizeof buf, "  %-16s %11zu %9zu %9.4f\n", "all", e.experiences, e.matched,
                e.ate_se2.position.rmse);
  o << buf;
  // With a scale too: what is left once a scale error shared by every
  // robot's odometry (which no merge can see) is taken out.
  std::snprintf(buf, sizeof buf, "  %-16s %11s %9zu %9.4f  (scale %.4f)\n", "all, Sim(2)", "", e.matched,
                e.ate_sim2.position.rmse, e.ate_sim2.transform.scale);
  o << buf;
}

json experience_json(const ExperienceEval& e) {
  json robots = json::array();
  for (const auto& r : e.robots) {
    robots.push_back(json{{"robot", r.robot},
                          {"experiences", r.experiences},
                          {"matched", r.matched},
                          {"rmse", r.has_truth && r.matched > 0 ? json(r.rmse) : json(nullptr)},
                          {"rmse_own_alignment", r.has_truth && r.matched > 0 ? json(r.rmse_own) : json(nullptr)},
                          {"rmse_own_alignment_sim2",
                           r.has_truth && r.matched > 0 ? json(r.rmse_own_sim2) : json(nullptr)},
                          {"scale_own_alignment", r.has_truth && r.matched > 0 ? json(r.scale_own) : json(nullptr)}});
  }
  return json{{"experiences", e.experiences}, {"matched", e.matched}, {"ate_se2", stats_json(e.ate_se2)},
              {"ate_sim2", stats_json(e.ate_sim2)}, {"robots", robots}};
}

}  // namespace

TrajectoryEval evaluate_trajectory(const std::vector<Pose2>& est, const std::vector<Pose2>& truth,
                                   const EvalOptions& options) {
  TrajectoryEval t;
  t.poses = est.size();
  const TimeMatch m = match_by_time(est, truth, options.time_tolerance);
  t.matched = m.est_index.size();
  t.max_abs_dt = m.max_abs_dt;
  std::vector<Pose2> a, b;
  a.reserve(t.matched);
  b.reserve(t.matched);
  for (std::size_t k = 0; k < t.matched; ++k) {
    a.push_back(est[m.est_index[k]]);
    b.push_back(truth[m.truth_index[k]]);
  }
  t.ate_se2 = ate(a, b, Alignment::SE2);
  t.ate_sim2 = ate(a, b, Alignment::Sim2);
  t.rpe = rpe(a, b, options.rpe_lengths, 1.0);
  t.rpe_sim2 = rpe(a, b, options.rpe_lengths, t.ate_sim2.transform.scale);
  return t;
}

ExperienceEval evaluate_experiences(const std::vector<Experience>& experiences,
                                    const std::map<std::int64_t, std::vector<Pose2>>& truths,
                                    double time_tolerance) {
  ExperienceEval r;
  r.experiences = experiences.size();
  std::map<std::int64_t, ExperienceEval::Robot> per_robot;
  std::vector<Pose2> est, truth;
  std::vector<std::int64_t> robot_of;
  for (const Experience& e : experiences) {
    ExperienceEval::Robot& pr = per_robot[e.robot];
    pr.robot = e.robot;
    ++pr.experiences;
    const auto it = truths.find(e.robot);
    pr.has_truth = it != truths.end();
    if (!pr.has_truth) continue;
    const auto k = nearest_in_time(it->second, e.t, time_tolerance);
    if (!k) continue;
    est.push_back(Pose2{e.t, e.x, e.y, e.th});
    truth.push_back(it->second[*k]);
    robot_of.push_back(e.robot);
    ++pr.matched;
  }
  r.matched = est.size();
  if (r.matched > 0) {
    r.ate_se2 = ate(est, truth, Alignment::SE2);
    r.ate_sim2 = ate(est, truth, Alignment::Sim2);
  }
  // Each robot's share of the error under the one alignment of the whole map.
  std::map<std::int64_t, double> sum_sq;
  for (std::size_t i = 0; i < est.size(); ++i) {
    const Point2 p = r.ate_se2.transform.apply(Point2{est[i].x, est[i].y});
    sum_sq[robot_of[i]] += (p.x - truth[i].x) * (p.x - truth[i].x) + (p.y - truth[i].y) * (p.y - truth[i].y);
  }
  for (auto& [id, pr] : per_robot) {
    if (pr.matched > 0) {
      pr.rmse = std::sqrt(sum_sq[id] / static_cast<double>(pr.matched));
      std::vector<Pose2> own_est, own_truth;
      for (std::size_t i = 0; i < est.size(); ++i) {
        if (robot_of[i] != id) continue;
        own_est.push_back(est[i]);
        own_truth.push_back(truth[i]);
      }
      pr.rmse_own = ate(own_est, own_truth, Alignment::SE2).position.rmse;
      const AteResult sim2 = ate(own_est, own_truth, Alignment::Sim2);
      pr.rmse_own_sim2 = sim2.position.rmse;
      pr.scale_own = sim2.transform.scale;
    }
    r.robots.push_back(pr);
  }
  return r;
}

namespace {

// summary.json's robot_id, when it says.
std::optional<std::int64_t> summary_robot_id(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return std::nullopt;
  std::ifstream in(file);
  const json j = json::parse(in, nullptr, false);
  if (j.is_object() && j.contains("robot_id") && j["robot_id"].is_number_integer())
    return j["robot_id"].get<std::int64_t>();
  return std::nullopt;
}

// Each robot's ground truth: DATASET's for the map's own robot, and those
// given with --truth-of for the others.
std::map<std::int64_t, std::vector<Pose2>> robot_truths(std::int64_t own, const std::vector<Pose2>& truth,
                                                        const fs::path& dataset_dir, const EvalOptions& options) {
  std::map<std::int64_t, std::vector<Pose2>> truths{{own, truth}};
  for (const auto& [id, dir] : options.robot_truths) {
    if (id == own) {
      throw InputError(dir.string() + ": robot " + std::to_string(id) +
                       " is the map's own robot, whose truth is --truth " + dataset_dir.string());
    }
    truths[id] = read_groundtruth(dir / "groundtruth.csv");
  }
  return truths;
}

std::vector<Pose2> dataset_truth(const fs::path& dataset_dir) {
  std::error_code ec;
  if (!fs::is_directory(dataset_dir, ec)) {
    throw InputError(dataset_dir.string() + ": not a directory (expected a dataset directory)");
  }
  auto truth = read_groundtruth(dataset_dir / "groundtruth.csv");
  if (truth.empty()) {
    throw InputError((dataset_dir / "groundtruth.csv").string() + ": no rows");
  }
  return truth;
}

// The map's linked pieces: experiences that no chain of links joins lie in
// different pieces, which nothing places relative to each other (a robot that
// lost track and never came back onto known ground). Union-find over the links.
void count_pieces(EvalReport& r, const std::vector<Experience>& exps, const std::vector<Link>& links) {
  std::unordered_map<std::int64_t, std::size_t> index;
  for (std::size_t i = 0; i < exps.size(); ++i) index.emplace(exps[i].id, i);
  std::vector<std::size_t> parent(exps.size());
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = i;
  auto root = [&](std::size_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (const Link& l : links) {
    const auto a = index.find(l.from), b = index.find(l.to);
    if (a != index.end() && b != index.end()) parent[root(a->second)] = root(b->second);
  }
  std::unordered_map<std::size_t, std::size_t> sizes;
  for (std::size_t i = 0; i < exps.size(); ++i) ++sizes[root(i)];
  r.pieces = sizes.size();
  r.largest_piece = 0;
  for (const auto& [piece, n] : sizes) r.largest_piece = std::max(r.largest_piece, n);
}

void count_map(EvalReport& r, const std::vector<Experience>& exps, const std::vector<Link>& links) {
  r.experiences = exps.size();
  r.links = links.size();
  count_pieces(r, exps, links);
  std::set<std::int64_t> templates, robots;
  for (const auto& e : exps) {
    templates.insert(e.template_id);
    robots.insert(e.robot);
  }
  r.templates_referenced = templates.size();
  r.robots = robots.size();
}

}  // namespace

EvalReport evaluate_map(const MapData& map, const std::string& name, std::int64_t own_robot,
                        std::optional<long long> templates, const fs::path& dataset_dir,
                        const EvalOptions& options) {
  EvalReport r;
  r.result_dir = name;
  r.dataset_dir = dataset_dir.string();
  const auto truth = dataset_truth(dataset_dir);
  r.truth_rows = truth.size();
  r.has_trajectory = false;
  r.templates = templates;
  count_map(r, map.experiences, map.links);
  r.own_robot = own_robot;
  r.experience_map =
      evaluate_experiences(map.experiences, robot_truths(own_robot, truth, dataset_dir, options), options.time_tolerance);
  if (r.experience_map.matched == 0) {
    throw InputError(name + ": no experience matches a ground truth by time");
  }
  return r;
}

EvalReport evaluate(const fs::path& result_dir, const fs::path& dataset_dir,
                    const EvalOptions& options) {
  std::error_code ec;
  if (!fs::exists(result_dir, ec)) {
    throw InputError(result_dir.string() + ": no such file or directory");
  }
  if (!fs::is_directory(result_dir, ec)) {
    throw InputError(result_dir.string() + ": not a directory (expected a replay output directory)");
  }
  EvalReport r;
  r.result_dir = result_dir.string();
  r.dataset_dir = dataset_dir.string();

  const auto truth = dataset_truth(dataset_dir);
  r.truth_rows = truth.size();
  r.has_trajectory = fs::exists(result_dir / "trajectory.tum", ec);
  const auto exps = read_experiences(result_dir / "experiences.csv");
  const auto links = read_links(result_dir / "links.csv");

  count_map(r, exps, links);
  if (fs::exists(result_dir / "summary.json", ec)) {
    const auto counts = read_summary_counts(result_dir / "summary.json");
    r.templates = counts.templates;
    if (counts.experiences && *counts.experiences != static_cast<long long>(r.experiences)) {
      r.warnings.push_back("summary.json says " + std::to_string(*counts.experiences) +
                           " experiences, experiences.csv has " + std::to_string(r.experiences));
    }
    if (counts.links && *counts.links != static_cast<long long>(r.links)) {
      r.warnings.push_back("summary.json says " + std::to_string(*counts.links) +
                           " links, links.csv has " + std::to_string(r.links));
    }
  } else {
    r.warnings.push_back("no summary.json: template count unknown");
  }

  // The map's experiences, each robot's against its own truth.
  r.own_robot = summary_robot_id(result_dir / "summary.json");
  const std::int64_t own = r.own_robot ? *r.own_robot : (r.robots == 1 ? exps.front().robot : 0);
  r.experience_map = evaluate_experiences(exps, robot_truths(own, truth, dataset_dir, options), options.time_tolerance);
  if (!r.has_trajectory) {
    if (r.experience_map.matched == 0) {
      throw InputError(result_dir.string() + ": no trajectory.tum, and no experience matches a ground truth by time");
    }
    return r;
  }

  const auto traj = read_tum(result_dir / "trajectory.tum");
  const auto closures = read_loop_closures(result_dir / "loop_closures.csv");
  r.map = evaluate_trajectory(traj, truth, options);
  if (r.map.matched == 0) {
    throw InputError((result_dir / "trajectory.tum").string() + ": none of its " +
                     std::to_string(traj.size()) + " poses matches a row of " +
                     (dataset_dir / "groundtruth.csv").string() + " by timestamp (within " +
                     fmt("%g", options.time_tolerance * 1e3) + " ms)");
  }
  if (r.map.matched < r.map.poses) {
    r.warnings.push_back(std::to_string(r.map.poses - r.map.matched) +
                         " trajectory poses have no ground truth within the time tolerance");
  }

  if (fs::exists(dataset_dir / "odometry.csv", ec)) {
    const auto odo = read_odometry(dataset_dir / "odometry.csv");
    if (!odo.empty()) {
      // Start at the ground-truth pose of the first odometry row (the first ground-truth
      // pose when the files have the same rows, as docs/formats.md requires).
      Pose2 start = truth.front();
      if (const auto k = nearest_in_time(truth, odo.front().t, options.time_tolerance)) {
        start = truth[*k];
      }
      r.odometry = evaluate_trajectory(dead_reckon(odo, start), truth, options);
    }
  }

  r.closure_params = options.closures;
  r.closures = closure_metrics(closures, truth, options.closures);
  r.closure_params.revisit_min_travel = r.closures.min_travel_used;
  r.closure_params.recall_window = r.closures.window_used;
  return r;
}

std::string format_report(const EvalReport& r) {
  std::ostringstream o;
  char buf[256];
  o << "RatSLAM evaluation\n";
  o << "  result   " << r.result_dir << "\n";
  o << "  truth    " << r.dataset_dir << "\n";
  if (r.has_trajectory) {
    std::snprintf(buf, sizeof buf, "  poses    %zu matched of %zu (ground truth rows %zu, max |dt| %.3f ms)\n",
                  r.map.matched, r.map.poses, r.truth_rows, r.map.max_abs_dt * 1e3);
  } else {
    std::snprintf(buf, sizeof buf, "  poses    none: the experiences only (ground truth rows %zu)\n", r.truth_rows);
  }
  o << buf;

  o << "\nMap\n";
  o << "  templates      " << (r.templates ? std::to_string(*r.templates) : std::string("n/a"))
    << " (" << r.templates_referenced << " referenced by experiences)\n";
  o << "  experiences    " << r.experiences << "\n";
  o << "  links          " << r.links << "\n";
  o << "  robots         " << r.robots << "\n";
  o << "  pieces         " << r.pieces;
  if (r.pieces > 1) o << " (not linked to each other; the largest has " << r.largest_piece << " experiences)";
  o << "\n";
  if (!r.has_trajectory) {
    o << "  trajectory     none (no trajectory.tum: the experiences only)\n";
    experience_section(o, r.experience_map);
    return o.str();
  }
  o << "  loop closures  " << r.closures.claimed << "\n";

  o << "\nAbsolute trajectory error (m; heading in deg)\n";
  std::snprintf(buf, sizeof buf, "  %-16s %7s %9s %9s %9s %9s %9s %9s\n", "trajectory", "n", "rmse",
                "mean", "median", "max", "head_rms", "scale");
  o << buf;
  ate_row(o, "map SE(2)", r.map.ate_se2, false);
  ate_row(o, "map Sim(2)", r.map.ate_sim2, true);
  if (r.odometry) {
    ate_row(o, "odometry SE(2)", r.odometry->ate_se2, false);
    ate_row(o, "odometry Sim(2)", r.odometry->ate_sim2, true);
  } else {
    o << "  odometry         n/a (no odometry.csv in the dataset)\n";
  }
  experience_section(o, r.experience_map);

  o << "\nRelative error per metre travelled (translation %, rotation deg/m; segments of"
       " ground-truth length)\n";
  std::snprintf(buf, sizeof buf, "  %9s %9s %10s %10s %10s %10s\n", "length(m)", "segments",
                "map %", "map deg/m", "odo %", "odo deg/m");
  o << buf;
  auto row = [&](const std::string& len, std::size_t segs, double mt, double mr,
                 const RpeSegmentStats* od, const RpeResult* odall) {
    std::string ot = "-", orr = "-";
    if (od != nullptr && od->segments > 0) {
      ot = fmt("%.3f", od->trans_per_m * 100.0);
      orr = fmt("%.4f", od->rot_per_m * kRadToDeg);
    } else if (odall != nullptr && odall->segments > 0) {
      ot = fmt("%.3f", odall->trans_per_m * 100.0);
      orr = fmt("%.4f", odall->rot_per_m * kRadToDeg);
    }
    std::snprintf(buf, sizeof buf, "  %9s %9zu %10.3f %10.4f %10s %10s\n", len.c_str(), segs,
                  mt * 100.0, mr * kRadToDeg, ot.c_str(), orr.c_str());
    o << buf;
  };
  for (std::size_t k = 0; k < r.map.rpe.per_length.size(); ++k) {
    const auto& s = r.map.rpe.per_length[k];
    if (s.segments == 0) continue;
    const RpeSegmentStats* od = nullptr;
    if (r.odometry && k < r.odometry->rpe.per_length.size()) od = &r.odometry->rpe.per_length[k];
    row(fmt("%g", s.length), s.segments, s.trans_per_m, s.rot_per_m, od, nullptr);
  }
  if (r.map.rpe.segments > 0) {
    row("all", r.map.rpe.segments, r.map.rpe.trans_per_m, r.map.rpe.rot_per_m, nullptr,
        r.odometry ? &r.odometry->rpe : nullptr);
  } else {
    o << "  (trajectory shorter than the shortest segment length)\n";
  }

  const auto& c = r.closures;
  std::snprintf(buf, sizeof buf,
                "\nLoop closures (tolerance %g m; revisit after >= %g m of travel%s; recall window"
                " +-%g m of travel)\n",
                r.closure_params.tolerance, c.min_travel_used,
                r.closure_params.revisit_min_time > 0
                    ? (" and >= " + fmt("%g", r.closure_params.revisit_min_time) + " s").c_str()
                    : "",
                c.window_used);
  o << buf;
  std::snprintf(buf, sizeof buf, "  claimed %zu, correct %zu, unverifiable %zu, precision %s\n",
                c.claimed, c.correct, c.unverifiable, fmt_opt(c.precision).c_str());
  o << buf;
  std::snprintf(buf, sizeof buf, "  revisit frames %zu, recalled %zu, recall %s\n", c.revisit_frames,
                c.recalled_frames, fmt_opt(c.recall).c_str());
  o << buf;
  std::snprintf(buf, sizeof buf, "  revisit episodes %zu, recalled %zu, episode recall %s\n",
                c.revisit_episodes, c.recalled_episodes, fmt_opt(c.episode_recall).c_str());
  o << buf;

  if (!r.warnings.empty()) {
    o << "\nWarnings\n";
    for (const auto& w : r.warnings) o << "  " << w << "\n";
  }
  return o.str();
}

std::string report_to_json(const EvalReport& r) {
  const auto& c = r.closures;
  json j;
  j["result_dir"] = r.result_dir;
  j["dataset_dir"] = r.dataset_dir;
  j["groundtruth_rows"] = r.truth_rows;
  j["counts"] = json{{"templates", r.templates ? json(*r.templates) : json(nullptr)},
                     {"templates_referenced", r.templates_referenced},
                     {"experiences", r.experiences},
                     {"links", r.links},
                     {"robots", r.robots},
                     {"pieces", r.pieces},
                     {"largest_piece", r.largest_piece},
                     {"loop_closures", c.claimed}};
  j["experience_map"] = experience_json(r.experience_map);
  j["map"] = r.has_trajectory ? trajectory_json(r.map) : json(nullptr);
  j["odometry"] = r.odometry ? trajectory_json(*r.odometry) : json(nullptr);
  j["loop_closures"] = json{{"tolerance", r.closure_params.tolerance},
                            {"revisit_min_travel", c.min_travel_used},
                            {"revisit_min_time", r.closure_params.revisit_min_time},
                            {"recall_window", c.window_used},
                            {"claimed", c.claimed},
                            {"correct", c.correct},
                            {"unverifiable", c.unverifiable},
                            {"precision", opt_json(c.precision)},
                            {"revisit_frames", c.revisit_frames},
                            {"recalled_frames", c.recalled_frames},
                            {"recall", opt_json(c.recall)},
                            {"revisit_episodes", c.revisit_episodes},
                            {"recalled_episodes", c.recalled_episodes},
                            {"episode_recall", opt_json(c.episode_recall)}};
  j["warnings"] = r.warnings;
  return j.dump(2) + "\n";
}

}  // namespace ratslam::eval
