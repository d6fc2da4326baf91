// ratslam_eval: plain data types shared by the readers, the metrics and the plotter.
//
// These structs are deliberately independent of ratslam_core so that any producer
// (the CSV readers in io.hpp, a future reader of the binary map file, a test) can fill
// them. Units: metres, seconds, radians (counter-clockwise positive).
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

namespace ratslam::eval {

/// A timestamped planar pose.
struct Pose2 {
  double t = 0.0;   ///< seconds
  double x = 0.0;   ///< metres
  double y = 0.0;   ///< metres
  double th = 0.0;  ///< heading, radians
};

/// A planar point (used for aligned positions).
struct Point2 {
  double x = 0.0;
  double y = 0.0;
};

/// One experience of the experience map (a row of experiences.csv).
struct Experience {
  std::int64_t id = 0;           ///< index in the map (0-based, dense)
  std::int64_t robot = 0;        ///< robot id
  std::int64_t seq = 0;          ///< that robot's sequence number
  double t = 0.0;                ///< creation time (s)
  double x = 0.0;                ///< relaxed pose in the map frame (m)
  double y = 0.0;
  double th = 0.0;
  std::int64_t template_id = 0;  ///< local view template index
  /// Where it was made in its robot's pose cells (cells; a map file's only, else NaN).
  double pc_x = std::numeric_limits<double>::quiet_NaN();
  double pc_y = std::numeric_limits<double>::quiet_NaN();
  double pc_th = std::numeric_limits<double>::quiet_NaN();
};

/// One link between two experiences (a row of links.csv).
struct Link {
  std::int64_t from = 0;
  std::int64_t to = 0;
  double d = 0.0;        ///< distance (m)
  double heading = 0.0;  ///< direction of `to` seen from `from`, relative to from's heading
  double facing = 0.0;   ///< change of heading
  double dt = 0.0;       ///< travel time (s)
};

/// One loop closure event (a row of loop_closures.csv): at time `t` (frame `frame`) the
/// robot moved from experience `from` into the existing experience `to`, created at `to_t`.
struct LoopClosure {
  double t = 0.0;
  std::int64_t frame = 0;
  std::int64_t from = 0;
  std::int64_t to = 0;
  double to_t = 0.0;
};

/// One odometry sample (a row of odometry.csv): mean speeds since the previous frame.
struct OdometrySample {
  double t = 0.0;
  double vtrans = 0.0;  ///< m/s
  double vrot = 0.0;    ///< rad/s
};

/// Everything the plotter needs: the map graph and the per-frame trajectory.
/// Filled by load_map_data() from a replay directory, or by any other map reader.
struct MapData {
  std::vector<Experience> experiences;  ///< indexed by Experience::id when dense
  std::vector<Link> links;
  std::vector<Pose2> trajectory;        ///< may be empty
  int pc_dim_xy = 0, pc_dim_th = 0;     ///< the pose cells' size (a map file's; 0 unknown)
};

}  // namespace ratslam::eval
