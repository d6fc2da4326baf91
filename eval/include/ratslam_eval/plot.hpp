// ratslam_eval: drawing an experience map the way the thesis's figures do.
//
// Experiences are small dots, links are lines between them, a filled circle marks the
// start (the first experience, id 0 / earliest) and an open circle the end (the last
// trajectory pose, i.e. where the experience current at the last frame put the robot;
// the last created experience when there is no trajectory). Equal axis scale with a
// margin, ticks and labels in metres. Optionally the ground truth, either overlaid on
// the map after SE(2) alignment (truth -> map frame, least squares over the poses matched
// by time) in another colour, or in a second panel beside the map. With several robots
// the experience dots are coloured per robot.
//
// Both outputs share one layout (PlotLayout), so a test can locate any map point in the
// picture. PNG via OpenCV; SVG written as plain text, where the map's links are the only
// <line> elements (one per drawable link; everything else uses path/circle/polyline/rect/text).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "ratslam_eval/io.hpp"  // InputError
#include "ratslam_eval/types.hpp"

namespace ratslam::eval {

enum class TruthLayout { Overlay, SideBySide };

struct PlotOptions {
  int width = 800;    ///< whole picture, pixels (both panels when side by side)
  int height = 800;
  std::string title;
  TruthLayout truth_layout = TruthLayout::Overlay;
  double margin_fraction = 0.05;  ///< extra range around the data on each side
  std::string unit = "m";         ///< of the axes
};

/// World (metres) -> pixel mapping of one panel.
struct PanelLayout {
  int left = 0, top = 0, width = 0, height = 0;  ///< the plotting area in pixels
  double x_min = 0, x_max = 1, y_min = 0, y_max = 1;  ///< world range shown
  double pixels_per_metre = 1.0;
  [[nodiscard]] double px(double x) const;  ///< column (may be fractional)
  [[nodiscard]] double py(double y) const;  ///< row (y grows upwards in the world)
};

struct PlotLayout {
  int width = 0, height = 0;
  PanelLayout map;
  std::optional<PanelLayout> truth_panel;  ///< side-by-side mode only
};

/// The pose cells as a box, x and y across and the heading upwards, seen obliquely:
/// the thesis's figure 21 draws a merge that way. The heading's cells are stretched
/// to the length of the x and y sides, so that the box is a cube.
struct CellBox {
  int dim_xy = 0, dim_th = 0;
};
/// Where the cell (x, y, th) is drawn: turned 30 degrees about the heading axis and
/// tilted 30 degrees towards the viewer; x runs to the front right, y into the
/// picture, th up.
Point2 oblique_cell_point(const CellBox& box, double x, double y, double th);

/// The content of a plot: the map and, optionally, the truth already placed.
struct PlotScene {
  MapData map;
  std::vector<Pose2> truth;  ///< in the map frame (overlay) or its own frame (side)
  bool has_truth = false;
  /// Places to point out (map frame), drawn as diamonds: where two maps merged.
  std::vector<Point2> marks;
  std::string mark_label = "merge";  ///< their legend entry
  /// Points the range shown must hold besides the map's (not drawn).
  std::vector<Point2> extent;
  /// A map in pose cells seen obliquely (pose_cell_view_3d): the cells' box is drawn,
  /// with its scales, instead of the plane's axes.
  std::optional<CellBox> cell_box;
};

/// The map in its pose cells instead of its frame, as the thesis's figure 21 shows a
/// merge: each experience where it was made in the pose cells, (x, y) in cells; the
/// links that do not wrap round the cells' torus; no trajectory (the end is the last
/// experience made). A merge moves a robot's experiences by f (eq. 3.10). Throws
/// InputError when the map has no pose-cell positions (a replay directory's
/// experiences.csv has none; a map file has).
MapData pose_cell_view(const MapData& map);
/// The same with the heading: each experience at oblique_cell_point of its cell, the
/// links that wrap round none of the three axes. Throws InputError as pose_cell_view.
MapData pose_cell_view_3d(const MapData& map);

/// One panel of a sheet: a scene and the caption above it (its numbers).
struct SheetPanel {
  PlotScene scene;
  std::string caption;
};

/// Several maps side by side in a grid, read row by row, as the thesis's figures
/// 20 to 28 show a merge step by step: each panel is a plot of its own (own scale,
/// axes, legend), captioned, under one title.
struct SheetOptions {
  int width = 0, height = 0;  ///< whole picture; 0: 520 x 520 per panel
  int columns = 0;            ///< 0: up to 3
  std::string title;
  std::string unit = "m";     ///< of every panel's axes
};

/// The grid of `n` panels: columns and rows (throws std::invalid_argument when a
/// panel would be smaller than a plot may be, 200 x 150).
struct SheetGrid {
  int columns = 1, rows = 1, panel_width = 0, panel_height = 0, top = 0, width = 0, height = 0;
};
SheetGrid sheet_grid(std::size_t n, const SheetOptions& options);

/// Builds the scene: with `truth`, matches it to the trajectory by time (1 ms) and, in
/// overlay mode, transforms it into the map frame by the SE(2) alignment. Throws
/// InputError when truth is given but no trajectory pose matches it.
PlotScene make_scene(const MapData& map, const std::optional<std::vector<Pose2>>& truth,
                     const PlotOptions& options);

PlotLayout compute_layout(const PlotScene& scene, const PlotOptions& options);

/// Encoded images (bytes of a PNG file / text of an SVG file).
std::string render_png(const PlotScene& scene, const PlotOptions& options);
std::string render_svg(const PlotScene& scene, const PlotOptions& options);

/// Renders by the extension of `out` (.png or .svg, case-insensitive) and writes the
/// file atomically. Throws std::invalid_argument on another extension.
void plot_to_file(const PlotScene& scene, const PlotOptions& options,
                  const std::filesystem::path& out);

/// A sheet of panels (at least one), encoded, and written the same way.
std::string render_sheet_png(const std::vector<SheetPanel>& panels, const SheetOptions& options);
std::string render_sheet_svg(const std::vector<SheetPanel>& panels, const SheetOptions& options);
void sheet_to_file(const std::vector<SheetPanel>& panels, const SheetOptions& options,
                   const std::filesystem::path& out);

/// A "nice" tick step (1, 2 or 5 times a power of ten) giving about `target` ticks.
double nice_tick_step(double range, int target = 6);

}  // namespace ratslam::eval
