// `ratslam calibrate-vo`: visual odometry's vtrans_scaling fitted to a
// recording's wheels, and what the fit does to a map made by the camera alone.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tool_test_util.hpp"

namespace ratslam::tools_test {
namespace {

using ::testing::HasSubstr;

// calibrate-vo's JSON for `dataset` (with `args` after it); null on failure.
nlohmann::json calibrate(const TempDir& t, const fs::path& dataset, const std::string& name,
                         const std::vector<std::string>& args = {}) {
    std::vector<std::string> a = {"calibrate-vo", dataset.string(), "--json", (t / (name + ".json")).string()};
    a.insert(a.end(), args.begin(), args.end());
    const RunResult r = run_ratslam(a, t / "logs");
    EXPECT_EQ(r.code, 0) << r.err;
    return read_json(t / (name + ".json"));
}

// The dataset's odometry.csv with every vtrans multiplied by `factor`.
void scale_wheel_speeds(const fs::path& dataset, double factor) {
    const std::vector<std::string> lines = read_lines(dataset / "odometry.csv");
    std::string out = lines.at(0) + "\n";
    for (std::size_t i = 1; i < lines.size(); ++i) {
        double t = 0, v = 0, w = 0;
        ASSERT_EQ(std::sscanf(lines[i].c_str(), "%lf,%lf,%lf", &t, &v, &w), 3) << lines[i];
        char row[128];
        std::snprintf(row, sizeof row, "%.17g,%.17g,%.17g\n", t, v * factor, w);
        out += row;
    }
    write_text(dataset / "odometry.csv", out);
}

// Robot A's map by visual odometry with vtrans_scaling `scaling`: its
// experience-map RMSE after one SE(2) alignment.
double visual_map_rmse(const TempDir& t, const fs::path& dataset, double scaling, const std::string& name) {
    const RunResult r = run_ratslam({"replay", dataset.string(), "--odometry", "visual", "--set",
                                     "vtrans_scaling=" + std::to_string(scaling), "--out", (t / name).string(),
                                     "--quiet", "--no-progress"},
                                    t / "logs");
    EXPECT_EQ(r.code, 0) << r.err;
    return map_rmse(experience_eval(t.path(), {(t / name).string(), "--truth", dataset.string()}, name + "-eval"));
}

TEST(ToolsCalibrateVo, TheFittedScalingTravelsAsFarAsTheWheelsAndMakesTheMap) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build";
#endif
    TempDir t;
    RunResult r = run_ratslam({"sim", "lab", "--out", (t / "sim").string(), "--seed", "1"}, t / "logs");
    ASSERT_EQ(r.code, 0) << r.err;
    const fs::path a = t / "sim" / "A";
    // At OpenRatSLAM's default the simulated camera's visual odometry travels
    // more than twice as far as the wheels (measured: 49.3 m against 21.5 m).
    const nlohmann::json at_default = calibrate(t, a, "default", {"--set", "vtrans_scaling=100"});
    ASSERT_TRUE(at_default.is_object());
    const nlohmann::json& tr = at_default.at("translation");
    const double wheels = tr.at("wheel_travel_m").get<double>(), fitted = tr.at("fitted_vtrans_scaling").get<double>();
    EXPECT_EQ(tr.at("vtrans_scaling").get<double>(), 100.0);
    EXPECT_GT(tr.at("vo_travel_m").get<double>(), 2.0 * wheels);
    EXPECT_EQ(tr.at("moving_frames").get<std::size_t>(), at_default.at("frames").get<std::size_t>() - 1);
    // The wheels' travel is the odometry's, frame by frame.
    double odometry_travel = 0.0, t_prev = 0.0;
    const std::vector<std::string> rows = read_lines(a / "odometry.csv");
    for (std::size_t i = 1; i < rows.size(); ++i) {
        double tt = 0, v = 0, w = 0;
        ASSERT_EQ(std::sscanf(rows[i].c_str(), "%lf,%lf,%lf", &tt, &v, &w), 3);
        if (i > 1) odometry_travel += std::fabs(v) * (tt - t_prev);
        t_prev = tt;
    }
    EXPECT_NEAR(wheels, odometry_travel, 1e-9 * odometry_travel);
    // The fit makes visual odometry travel what the wheels did ...
    const nlohmann::json at_fit = calibrate(t, a, "fit", {"--set", "vtrans_scaling=" + std::to_string(fitted)});
    ASSERT_TRUE(at_fit.is_object());
    EXPECT_NEAR(at_fit.at("translation").at("vo_travel_m").get<double>(), wheels, 1e-5 * wheels);
    EXPECT_NEAR(at_fit.at("translation").at("fitted_vtrans_scaling").get<double>(), fitted, 1e-5 * fitted);
    // ... and scales with the wheels: twice their speed, twice the scaling.
    const fs::path doubled = t / "doubled";
    copy_dataset_range(a, doubled, 0, dataset_frames(a));
    scale_wheel_speeds(doubled, 2.0);
    const nlohmann::json twice = calibrate(t, doubled, "twice", {"--set", "vtrans_scaling=100"});
    ASSERT_TRUE(twice.is_object());
    EXPECT_NEAR(twice.at("translation").at("fitted_vtrans_scaling").get<double>(), 2.0 * fitted, 1e-9 * fitted);
    // Rotation is checked, not fitted: the turns of both are reported.
    const nlohmann::json& rot = at_default.at("rotation");
    EXPECT_GT(rot.at("wheel_turn_deg").get<double>(), 360.0);
    EXPECT_GT(rot.at("vo_turn_deg").get<double>(), 0.5 * rot.at("wheel_turn_deg").get<double>());
    EXPECT_NEAR(rot.at("deg_per_column").get<double>(), 75.0 / 64.0, 1e-9);
    // Turns under a column a frame read as none (measured: 102 of 321 turning frames).
    EXPECT_GT(rot.at("turning_frames_read_straight").get<std::size_t>(), 0u);
    EXPECT_LT(rot.at("turning_frames_read_straight").get<std::size_t>(), rot.at("turning_frames").get<std::size_t>());
    // The map by the camera alone: measured 2.25 m at 100, 0.165 m at the fit.
    const double rmse_default = visual_map_rmse(t, a, 100.0, "vo100"), rmse_fit = visual_map_rmse(t, a, fitted, "vofit");
    RecordProperty("vo_map_rmse_default", std::to_string(rmse_default));
    RecordProperty("vo_map_rmse_fitted", std::to_string(rmse_fit));
    EXPECT_LT(rmse_fit, 0.25 * rmse_default) << rmse_default << " m at 100, " << rmse_fit << " m at " << fitted;
    EXPECT_LT(rmse_fit, 0.5);
}

TEST(ToolsCalibrateVo, BadInputIsRefusedByNameAndWritesNothing) {
    TempDir t;
    const fs::path logs = t / "logs";
    RunResult r = run_ratslam({"calibrate-vo"}, logs);
    EXPECT_EQ(r.code, 2);
    r = run_ratslam({"calibrate-vo", (t / "missing").string()}, logs);
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr("missing"));
    r = run_ratslam({"calibrate-vo", (t / "missing").string(), "--set", "no_such_key=1"}, logs);
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.err, HasSubstr("no_such_key"));
    r = run_ratslam({"calibrate-vo", (t / "missing").string(), "--frobnicate"}, logs);
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.err, HasSubstr("--frobnicate"));

    // Wheels that never move: nothing to fit, and no JSON.
    const fs::path still = t / "still";
    write_tiny_dataset(still, 20);
    scale_wheel_speeds(still, 0.0);
    r = run_ratslam({"calibrate-vo", still.string(), "--json", (t / "still.json").string()}, logs);
    EXPECT_EQ(r.code, 3) << r.err;
    EXPECT_THAT(r.err, HasSubstr("nothing to fit: the wheels moved on 0 of 20 frames"));
    EXPECT_FALSE(fs::exists(t / "still.json"));

    // Moving, but the JSON cannot be written: named, nothing left behind.
    const fs::path moving = t / "moving";
    write_tiny_dataset(moving, 20);
    r = run_ratslam({"calibrate-vo", moving.string(), "--json", (t / "no-dir" / "c.json").string()}, logs);
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr("no-dir"));
    EXPECT_FALSE(fs::exists(t / "no-dir"));
    r = run_ratslam({"calibrate-vo", moving.string(), "--json", (t / "c.json").string()}, logs);
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(read_json(t / "c.json").is_object());
}

}  // namespace
}  // namespace ratslam::tools_test
