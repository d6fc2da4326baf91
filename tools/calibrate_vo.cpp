#include "calibrate_vo.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numeric>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_args.hpp"
#include "ratslam/angles.hpp"
#include "ratslam/visual_odometry.hpp"
#include "ratslam_io/files.hpp"
#include "ratslam_io/frame_source.hpp"
#include "replay.hpp"

namespace ratslam::tools {
namespace {

void usage(std::FILE* f) {
    std::fputs(
        "usage: ratslam calibrate-vo DATASET [--config FILE] [--set KEY=VALUE]... [--json FILE]\n"
        "  Plays the recording's frames through visual odometry and fits vtrans_scaling to the\n"
        "  recording's wheel odometry, so that it travels as far as the wheels over the frames\n"
        "  they moved on: the value to put in the configuration of a robot or dataset mapped by\n"
        "  its camera (`replay --odometry visual`, ratslamd without [encoders]). Its rotation is\n"
        "  checked against the wheels' (camera_fov_deg is the lens's: not fitted).\n"
        "  --config  TOML (.toml) or OpenRatSLAM INI config; default DATASET/config.ini if present\n"
        "  --set KEY=VALUE  a configuration key over the configuration (repeatable)\n"
        "  --json    the measurements as JSON (written atomically)\n"
        "  Exit status: 0 fitted, 1 bad input (or no wheel odometry), 2 bad arguments,\n"
        "  3 nothing to fit (the wheels never moved, or the view never changed)\n",
        f);
}

// One pass: visual odometry as configured but with the translation unscaled
// and uncapped (vtrans_scaling 1, no vtrans_max), so that every frame's
// profile difference is measured as it is.
bool measure(io::FrameSource& reader, const VisualOdometryParams& configured, VoCalibration& c, std::string& error) {
    VisualOdometryParams raw = configured;
    raw.vtrans_scaling = 1.0;
    raw.vtrans_max = std::numeric_limits<double>::infinity();
    VisualOdometry vo(raw, reader.width(), reader.height());
    io::Frame frame;
    double still_difference = 0.0;
    const double rad_per_column = configured.camera_fov_deg * kPi / 180.0 / reader.width();
    std::vector<double> moving_differences;
    moving_differences.reserve(reader.size());
    bool has_previous = false;
    double t_previous = 0.0;
    while (reader.next(frame, error)) {
        const ImageView view{frame.pixels.data(), frame.width, frame.height, frame.width};
        const double dt = has_previous && frame.t > t_previous ? frame.t - t_previous : 0.0;
        const Odometry o = vo.process(view, dt);
        has_previous = true;
        t_previous = frame.t;
        ++c.frames;
        if (dt <= 0.0 || frame.odometry_gap) continue;
        // Profile difference per frame at the nominal rate (what vtrans_scaling multiplies).
        const double difference = o.vtrans * dt * configured.camera_hz;
        const double wheel_step = std::fabs(frame.vtrans) * dt;
        if (wheel_step >= kMovingM) {
            ++c.moving;
            c.wheel_travel_m += wheel_step;
            moving_differences.push_back(difference);
        } else {
            ++c.still;
            still_difference += difference;
        }
        const double wheel_turn = std::fabs(frame.vrot * dt), vo_turn = std::fabs(o.vrot * dt);
        c.wheel_turn_rad += wheel_turn;
        c.vo_turn_rad += vo_turn;
        if (wheel_turn >= 0.1 * rad_per_column) {
            ++c.turning;
            if (vo_turn == 0.0) ++c.turning_read_straight;
        }
    }
    if (!error.empty()) return false;
    c.vtrans_scaling = configured.vtrans_scaling;
    c.vtrans_max = configured.vtrans_max;
    c.camera_fov_deg = configured.camera_fov_deg;
    c.deg_per_column = rad_per_column * 180.0 / kPi;
    const double difference_moving = std::accumulate(moving_differences.begin(), moving_differences.end(), 0.0);
    c.vo_travel_m = difference_moving * configured.vtrans_scaling / configured.camera_hz;
    if (difference_moving > 0.0) c.fitted_vtrans_scaling = c.wheel_travel_m * configured.camera_hz / difference_moving;
    for (const double d : moving_differences)
        if (d * c.fitted_vtrans_scaling > configured.vtrans_max) ++c.capped;
    c.still_vo_travel_m = still_difference * c.fitted_vtrans_scaling / configured.camera_hz;
    return true;
}

nlohmann::ordered_json calibration_json(const VoCalibrationOptions& o, const std::string& config_path,
                                        const VoCalibration& c) {
    nlohmann::ordered_json j;
    j["dataset"] = o.dataset;
    j["configuration"] = config_label(config_path);
    j["frames"] = c.frames;
    j["translation"] = {{"moving_frames", c.moving},
                        {"wheel_travel_m", c.wheel_travel_m},
                        {"vo_travel_m", c.vo_travel_m},
                        {"vtrans_scaling", c.vtrans_scaling},
                        {"fitted_vtrans_scaling", c.fitted_vtrans_scaling},
                        {"vtrans_max", c.vtrans_max},
                        {"capped_frames", c.capped},
                        {"still_frames", c.still},
                        {"still_vo_travel_m", c.still_vo_travel_m}};
    j["rotation"] = {{"wheel_turn_deg", c.wheel_turn_rad * 180.0 / kPi},
                     {"vo_turn_deg", c.vo_turn_rad * 180.0 / kPi},
                     {"camera_fov_deg", c.camera_fov_deg},
                     {"deg_per_column", c.deg_per_column},
                     {"turning_frames", c.turning},
                     {"turning_frames_read_straight", c.turning_read_straight}};
    return j;
}

void print(const VoCalibration& c) {
    std::printf("translation  wheels %.3f m over %zu moving frames, visual odometry %.3f m at vtrans_scaling %g\n",
                c.wheel_travel_m, c.moving, c.vo_travel_m, c.vtrans_scaling);
    std::printf("             vtrans_scaling = %.4g   (%zu of those frames would reach vtrans_max %g)\n",
                c.fitted_vtrans_scaling, c.capped, c.vtrans_max);
    if (c.still > 0)
        std::printf("             standing still (%zu frames) it would read %.3f m of travel\n", c.still,
                    c.still_vo_travel_m);
    std::printf("rotation     wheels %.1f deg, visual odometry %.1f deg (%.0f%%) at camera_fov_deg %g, %.3g deg a column\n",
                c.wheel_turn_rad * 180.0 / kPi, c.vo_turn_rad * 180.0 / kPi,
                c.wheel_turn_rad > 0.0 ? 100.0 * c.vo_turn_rad / c.wheel_turn_rad : 0.0, c.camera_fov_deg,
                c.deg_per_column);
    std::printf("             %zu of the %zu frames the wheels turned on read as straight (a turn under a\n"
                "             column a frame reads as none: a compass, or a narrower lens, heads it)\n",
                c.turning_read_straight, c.turning);
}

}  // namespace

int run_calibrate_vo(const VoCalibrationOptions& o, VoCalibration* out) {
    Params params;
    io::GeneralConfig general;
    std::string config_path;
    if (!resolve_config(o.config, o.dataset, o.settings, params, general, config_path)) return 1;
    std::string error;
    const std::unique_ptr<io::FrameSource> source =
        io::open_frame_source(o.dataset, io::BagTopics{"", "", general.topic_root}, error);
    if (!source) {
        std::fprintf(stderr, "ratslam calibrate-vo: %s\n", error.c_str());
        return 1;
    }
    if (!source->has_odometry()) {
        std::fprintf(stderr, "ratslam calibrate-vo: %s has no wheel odometry to calibrate against\n",
                     o.dataset.c_str());
        return 1;
    }
    VoCalibration c;
    if (!measure(*source, params.vo, c, error)) {
        std::fprintf(stderr, "ratslam calibrate-vo: %s\n", error.c_str());
        return 1;
    }
    if (out != nullptr) *out = c;
    std::printf("ratslam calibrate-vo: %s, %zu frames (%s)\n", o.dataset.c_str(), c.frames,
                config_label(config_path).c_str());
    if (c.moving == 0 || !(c.fitted_vtrans_scaling > 0.0)) {
        std::fprintf(stderr,
                     "ratslam calibrate-vo: nothing to fit: the wheels moved on %zu of %zu frames, "
                     "visual odometry read %.3f m there at vtrans_scaling %g\n",
                     c.moving, c.frames, c.vo_travel_m, c.vtrans_scaling);
        return 3;
    }
    print(c);
    if (!o.json.empty() && !io::write_file_atomic(o.json, calibration_json(o, config_path, c).dump(2) + "\n", error)) {
        std::fprintf(stderr, "ratslam calibrate-vo: %s\n", error.c_str());
        return 1;
    }
    return 0;
}

int calibrate_vo_main(int argc, char** argv) {
    VoCalibrationOptions o;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&](const char* name) -> const char* {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "ratslam calibrate-vo: %s needs a value\n", name);
                return nullptr;
            }
            return argv[++i];
        };
        if (a == "-h" || a == "--help") {
            usage(stdout);
            return 0;
        } else if (a == "--config" || a == "--json") {
            const char* v = value(a.c_str());
            if (v == nullptr) return 2;
            (a == "--config" ? o.config : o.json) = v;
        } else if (a == "--set") {
            const char* v = value("--set");
            if (v == nullptr || !add_setting("calibrate-vo", v, o.settings)) return 2;
        } else if (!take_dataset_argument("calibrate-vo", a, o.dataset, usage)) {
            return 2;
        }
    }
    if (o.dataset.empty()) {
        usage(stderr);
        return 2;
    }
    return run_calibrate_vo(o);
}

}  // namespace ratslam::tools
