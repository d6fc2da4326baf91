// ratslam_eval: the whole evaluation of a replay output directory against a dataset
// (what `ratslam eval` prints). See metrics.hpp for the definitions and
// docs/evaluation.md for the rules.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "ratslam_eval/metrics.hpp"
#include "ratslam_eval/types.hpp"

namespace ratslam::eval {

struct EvalOptions {
  ClosureParams closures;                        ///< tolerance etc.
  std::vector<double> rpe_lengths = default_rpe_lengths();
  double time_tolerance = 1e-3;                  ///< s, trajectory <-> truth matching
  /// Ground truth (dataset directories) of other robots whose experiences are in the
  /// map: `--truth-of ROBOT=DATASET`. The main truth also covers the map's own robot.
  std::map<std::int64_t, std::filesystem::path> robot_truths;
};

/// The map itself: every experience against its robot's ground truth at the time it
/// was created, with one SE(2) alignment for the whole map (a merged map is one frame).
struct ExperienceEval {
  struct Robot {
    std::int64_t robot = 0;
    std::size_t experiences = 0, matched = 0;
    double rmse = 0.0;      ///< after the whole map's alignment
    double rmse_own = 0.0;  ///< after an alignment of this robot's experiences alone (its part's shape)
    /// The same with a scale too (Sim(2)): the part's shape whatever its size,
    /// and the scale that fits it (odometry that over-reads every robot's
    /// travel alike shows here, not as shape).
    double rmse_own_sim2 = 0.0, scale_own = 1.0;
    bool has_truth = false;
  };
  std::size_t experiences = 0, matched = 0;
  AteResult ate_se2;
  AteResult ate_sim2;  ///< the whole map aligned with a scale too
  std::vector<Robot> robots;  ///< by robot id
};

/// Pairs each experience with its robot's truth row nearest in time (within
/// `time_tolerance`); robots without truth are counted but not evaluated.
ExperienceEval evaluate_experiences(const std::vector<Experience>& experiences,
                                    const std::map<std::int64_t, std::vector<Pose2>>& truths,
                                    double time_tolerance);

/// ATE / RPE of one trajectory (the map's or the odometry's).
struct TrajectoryEval {
  std::size_t poses = 0;     ///< poses of the trajectory
  std::size_t matched = 0;   ///< poses matched to a truth row
  double max_abs_dt = 0.0;   ///< largest |t_est - t_truth| among the matches
  AteResult ate_se2;
  AteResult ate_sim2;
  RpeResult rpe;             ///< metric (scale 1)
  RpeResult rpe_sim2;        ///< with the Sim(2) scale applied to the estimate
};

struct EvalReport {
  std::string result_dir;
  std::string dataset_dir;
  std::size_t truth_rows = 0;

  std::optional<long long> templates;  ///< from summary.json, when it says
  std::size_t templates_referenced = 0;  ///< distinct template_id in experiences.csv
  std::size_t experiences = 0;
  std::size_t links = 0;
  std::size_t robots = 0;                ///< distinct robot ids
  std::size_t pieces = 0;                ///< parts of the map no chain of links joins
  std::size_t largest_piece = 0;         ///< experiences in the largest of them

  bool has_trajectory = true;              ///< RESULT/trajectory.tum exists
  TrajectoryEval map;
  std::optional<TrajectoryEval> odometry;  ///< when DATASET/odometry.csv exists
  std::optional<std::int64_t> own_robot;   ///< the replaying robot (summary.json robot_id)
  ExperienceEval experience_map;

  ClosureResult closures;
  ClosureParams closure_params;            ///< with the defaults resolved
  std::vector<std::string> warnings;       ///< e.g. count mismatches with summary.json
};

/// Evaluates the trajectory of a matched set. `est` and `truth` pair by index.
TrajectoryEval evaluate_trajectory(const std::vector<Pose2>& est, const std::vector<Pose2>& truth,
                                   const EvalOptions& options);

/// Reads RESULT/{trajectory.tum, experiences.csv, links.csv, loop_closures.csv,
/// summary.json (optional)} and DATASET/{groundtruth.csv, odometry.csv (optional)} and
/// computes everything. Throws InputError on bad input (also when no pose matches).
/// A RESULT without trajectory.tum (a merged map from `ratslam merge --out-dir`) is
/// evaluated on its experiences only. DATASET is the truth of the map's own robot
/// (summary.json's robot_id; else the only robot; else robot 0).
EvalReport evaluate(const std::filesystem::path& result_dir,
                    const std::filesystem::path& dataset_dir, const EvalOptions& options = {});

/// Evaluates a map read by the caller (a robot's map file, which this library
/// does not read) on its experiences only: `own_robot`'s against DATASET's
/// truth, the others' against options.robot_truths. `name` names it in the
/// report; `templates` is its template count, when known.
EvalReport evaluate_map(const MapData& map, const std::string& name, std::int64_t own_robot,
                        std::optional<long long> templates, const std::filesystem::path& dataset_dir,
                        const EvalOptions& options = {});

/// Readable multi-line table.
std::string format_report(const EvalReport& report);
/// JSON text (pretty printed, undefined values as null).
std::string report_to_json(const EvalReport& report);

}  // namespace ratslam::eval
