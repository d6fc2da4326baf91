#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "ratslam_sim/scenarios.hpp"
#include "test_util.hpp"

using namespace ratslam::sim;
namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.141592653589793;

std::map<std::string, std::string> read_kv(const std::string& path) {
    std::map<std::string, std::string> kv;
    std::istringstream in(simtest::read_file(path));
    std::string line;
    while (std::getline(in, line)) {
        const auto eq = line.find('=');
        if (eq != std::string::npos) kv[line.substr(0, eq)] = line.substr(eq + 1);
    }
    return kv;
}

std::vector<std::string> split(const std::string& s) {
    std::vector<std::string> v;
    std::istringstream in(s);
    std::string item;
    while (std::getline(in, item, ',')) v.push_back(item);
    return v;
}

std::vector<Vec2> path_of(const simtest::Csv& gt) {
    std::vector<Vec2> p;
    for (const auto& r : gt.rows) p.push_back({r[1], r[2]});
    return p;
}

// Smallest distance from any point of `a` to the polyline through `b`'s points.
double closest_approach(const std::vector<Vec2>& a, const std::vector<Vec2>& b) {
    Route rb;
    rb.points = b;
    double best = 1e300;
    for (std::size_t i = 0; i < a.size(); i += 3) best = std::min(best, rb.distance_to(a[i]));
    return best;
}

// Length of `a`'s path lying within `tol` of `b`'s path.
double shared_length(const std::vector<Vec2>& a, const std::vector<Vec2>& b, double tol) {
    Route rb;
    rb.points = b;
    double len = 0;
    for (std::size_t i = 1; i < a.size(); ++i)
        if (rb.distance_to(a[i]) < tol) len += norm(a[i] - a[i - 1]);
    return len;
}

struct Loaded {
    simtest::Csv odo, gt, compass;
    std::map<std::string, std::string> config;
    std::size_t frames = 0;
};

void check_dataset(const std::string& dir, const Scenario& sc, Loaded& out) {
    SCOPED_TRACE(dir);
    out.odo = simtest::read_csv(dir + "/odometry.csv");
    out.gt = simtest::read_csv(dir + "/groundtruth.csv");
    out.compass = simtest::read_csv(dir + "/compass.csv");
    out.config = read_kv(dir + "/config.ini");
    EXPECT_EQ(out.odo.header, "t,vtrans,vrot");
    EXPECT_EQ(out.gt.header, "t,x,y,th");
    EXPECT_EQ(out.compass.header, "t,heading");
    std::size_t n = 0;
    for (const auto& e : fs::directory_iterator(dir + "/frames")) {
        (void)e;
        ++n;
    }
    out.frames = n;
    ASSERT_GT(n, 50u);
    EXPECT_LE(n, 2000u);
    ASSERT_EQ(out.odo.rows.size(), n);
    ASSERT_EQ(out.gt.rows.size(), n);
    ASSERT_EQ(out.compass.rows.size(), n);
    char name[48];
    const std::string header = "P5\n" + std::to_string(sc.camera.width) + " " + std::to_string(sc.camera.height) + "\n255\n";
    for (std::size_t i = 0; i < n; i += 97) {
        std::snprintf(name, sizeof name, "/frames/%06zu.pgm", i);
        const std::string pgm = simtest::read_file(dir + name);
        ASSERT_EQ(pgm.size(), header.size() + static_cast<std::size_t>(sc.camera.width * sc.camera.height)) << name;
        EXPECT_EQ(pgm.substr(0, header.size()), header);
    }
    for (std::size_t i = 0; i < n; ++i) {
        ASSERT_EQ(out.odo.rows[i].size(), 3u);
        ASSERT_EQ(out.gt.rows[i].size(), 4u);
        EXPECT_EQ(out.odo.rows[i][0], out.gt.rows[i][0]);
        if (i > 0) {
            EXPECT_GT(out.odo.rows[i][0], out.odo.rows[i - 1][0]);
            // The robot never passes through a wall or obstacle.
            EXPECT_FALSE(sc.world.blocked({out.gt.rows[i - 1][1], out.gt.rows[i - 1][2]},
                                          {out.gt.rows[i][1], out.gt.rows[i][2]}, 0.05))
                << "frame " << i;
        }
    }
    for (const char* key : {"image_crop_x_min", "image_crop_x_max", "image_crop_y_min", "image_crop_y_max",
                            "template_x_size", "template_y_size", "vt_shift_match", "vt_step_match",
                            "vt_match_threshold", "vt_panoramic", "vt_normalisation", "vt_patch_normalise",
                            "pc_dim_xy", "pc_cell_x_size", "exp_delta_pc_threshold", "pc_vt_inject_energy",
                            "exp_loops", "exp_initial_em_deg"})
        EXPECT_EQ(out.config.count(key), 1u) << key;
    // A peer's threshold only where the scenario has one (else vt_match_threshold holds).
    const double peer_threshold = tuning_for(sc.name)->vt_peer_match_threshold;
    ASSERT_EQ(out.config.count("vt_peer_match_threshold"), peer_threshold > 0.0 ? 1u : 0u);
    if (peer_threshold > 0.0) {
        EXPECT_EQ(std::stod(out.config["vt_peer_match_threshold"]), peer_threshold);
    }
    // A template's decay only where the scenario sets one (else OpenRatSLAM's 1.0).
    const double decay = tuning_for(sc.name)->vt_active_decay;
    ASSERT_EQ(out.config.count("vt_active_decay"), decay > 0.0 ? 1u : 0u);
    if (decay > 0.0) {
        EXPECT_EQ(std::stod(out.config["vt_active_decay"]), decay);
    }
    // [ratslam] last, so that keys added at the end of the file are its own.
    const std::string ini = simtest::read_file(dir + "/config.ini");
    EXPECT_EQ(ini.rfind("[visual_odometry]\ncamera_fov_deg=", 0), 0u);
    EXPECT_NE(ini.find("\n\n[ratslam]\n"), std::string::npos);
    EXPECT_EQ(ini.find('[', ini.find("[ratslam]") + 1), std::string::npos);
    EXPECT_NEAR(std::stod(out.config["exp_initial_em_deg"]), out.gt.rows[0][3] * 180.0 / kPi, 1e-5);
    EXPECT_EQ(std::stoi(out.config["vt_panoramic"]), sc.camera.panoramic ? 1 : 0);
    // Visual odometry's degrees per column: the camera's horizontal field of view.
    ASSERT_EQ(out.config.count("camera_fov_deg"), 1u);
    EXPECT_NEAR(std::stod(out.config["camera_fov_deg"]), sc.camera.panoramic ? 360.0 : sc.camera.hfov * 180.0 / kPi,
                1e-5);
    // And its metres per profile difference: the scenario's, not OpenRatSLAM's 100.
    ASSERT_EQ(out.config.count("vtrans_scaling"), 1u);
    EXPECT_EQ(std::stod(out.config["vtrans_scaling"]), tuning_for(sc.name)->vtrans_scaling);
    EXPECT_LT(std::stod(out.config["vtrans_scaling"]), 50.0);

    EXPECT_EQ(std::stoi(out.config["image_crop_x_max"]), sc.camera.width);
    EXPECT_NE(simtest::read_file(dir + "/SOURCE.md").find(sc.name), std::string::npos);
}

class ScenarioTest : public testing::TestWithParam<std::string> {};

}  // namespace

TEST_P(ScenarioTest, GeneratesValidOverlappingDatasets) {
    const std::string name = GetParam();
    simtest::TempDir tmp;
    std::string err;
    ASSERT_TRUE(generate(name, tmp / "out", 1, &err)) << err;
    Scenario sc;
    ASSERT_TRUE(build_scenario(name, 1, sc));

    const auto listing = read_kv(tmp / "out/scenario.txt");
    EXPECT_EQ(listing.at("scenario"), name);
    const auto robots = split(listing.at("robots"));
    ASSERT_FALSE(robots.empty());
    EXPECT_EQ(robots.front(), "A");
    std::map<std::string, Loaded> data;
    std::vector<std::string> all = robots;
    if (!listing.at("single").empty()) all.push_back("single");
    for (const std::string& r : all) {
        check_dataset(tmp / ("out/" + r), sc, data[r]);
        EXPECT_EQ(std::to_string(data[r].frames), listing.at(r + ".frames"));
    }
    if (name == "loop") {
        EXPECT_EQ(robots.size(), 1u);
        EXPECT_FALSE(fs::exists(tmp / "out/single"));
        return;
    }
    ASSERT_TRUE(data.count("single"));
    const auto single = path_of(data["single"].gt);
    for (std::size_t k = 0; k < robots.size(); ++k) {
        const auto path = path_of(data[robots[k]].gt);
        // Every robot's path is part of the single robot's drive.
        EXPECT_LT(closest_approach(path, single), 0.3);
        double worst = 0;
        for (std::size_t i = 0; i < path.size(); i += 5) {
            Route rs;
            rs.points = single;
            worst = std::max(worst, rs.distance_to(path[i]));
        }
        EXPECT_LT(worst, 0.3) << robots[k] << " leaves the single route";
        if (k == 0) continue;
        // Each robot overlaps its predecessor over at least a couple of metres.
        const auto prev = path_of(data[robots[k - 1]].gt);
        EXPECT_LT(closest_approach(path, prev), 0.3) << robots[k];
        EXPECT_GT(shared_length(path, prev, 0.3), 2.0) << robots[k];
    }
    const auto a = path_of(data["A"].gt);
    const auto b = path_of(data["B"].gt);
    if (name == "circle") {
        EXPECT_TRUE(sc.camera.panoramic);
        // B starts near where A stopped and covers all of A's path.
        EXPECT_LT(norm(b.front() - a.back()), 0.5);
        EXPECT_LT(closest_approach(a, b), 0.05);
        EXPECT_GT(data["B"].frames, 2 * data["A"].frames);
    }
    if (name == "lab") {
        // B starts where A never went and ends at A's start/end point.
        Route ra;
        ra.points = a;
        EXPECT_GT(ra.distance_to(b.front()), 1.5);
        EXPECT_LT(norm(b.back() - a.front()), 0.2);
        EXPECT_LT(norm(a.back() - a.front()), 0.2);
    }
    if (name == "roads") {
        EXPECT_EQ(robots.size(), 5u);
    }
    if (name == "aliased") {
        EXPECT_GE(robots.size(), 2u);
    }
}

INSTANTIATE_TEST_SUITE_P(All, ScenarioTest, testing::Values("loop", "circle", "lab", "roads", "aliased"),
                         [](const testing::TestParamInfo<std::string>& i) { return i.param; });

TEST(Scenarios, ListMatchesTheTuningTable) {
    const auto list = list_scenarios();
    EXPECT_EQ(list.size(), 5u);
    for (const auto& s : list) {
        EXPECT_NE(tuning_for(s.name), nullptr) << s.name;
        Scenario sc;
        EXPECT_TRUE(build_scenario(s.name, 1, sc));
        EXPECT_FALSE(sc.runs.empty());
    }
    EXPECT_EQ(tuning_for("nope"), nullptr);
    Scenario sc;
    EXPECT_FALSE(build_scenario("nope", 1, sc));
}

namespace {

// Every byte a scenario's datasets would be written with, per file name.
std::map<std::string, std::string> serialized(const std::string& name, std::uint64_t seed) {
    Scenario sc;
    EXPECT_TRUE(build_scenario(name, seed, sc));
    std::map<std::string, std::string> m;
    for (const RobotRun& run : sc.runs) {
        const Dataset d = simulate_run(sc, run);
        for (std::size_t i = 0; i < d.frames.size(); ++i)
            m[run.name + "/frames/" + std::to_string(i)] = encode_pgm(d.frames[i]);
        m[run.name + "/odometry.csv"] = odometry_csv(d.samples);
        m[run.name + "/groundtruth.csv"] = groundtruth_csv(d.samples);
        m[run.name + "/compass.csv"] = compass_csv(d.samples);
        m[run.name + "/config.ini"] = d.config_ini;
        m[run.name + "/SOURCE.md"] = d.source_md;
    }
    return m;
}

}  // namespace

// (The files written are exactly these bytes: see Cli.GeneratesTheLoopScenario.)
TEST(Scenarios, SameSeedIsByteIdenticalDifferentSeedDiffers) {
    const auto a = serialized("circle", 7);
    const auto b = serialized("circle", 7);
    const auto c = serialized("circle", 8);
    ASSERT_GT(a.size(), 100u);
    EXPECT_TRUE(a == b);
    EXPECT_NE(a.at("A/odometry.csv"), c.at("A/odometry.csv"));
    EXPECT_NE(a.at("A/frames/10"), c.at("A/frames/10"));
    EXPECT_NE(a.at("B/frames/10"), c.at("B/frames/10"));
    // Runs of one scenario see different lighting.
    EXPECT_NE(a.at("A/SOURCE.md").substr(a.at("A/SOURCE.md").find("- Lighting")),
              a.at("B/SOURCE.md").substr(a.at("B/SOURCE.md").find("- Lighting")));
}

TEST(Scenarios, OwnWheelsAreDrawnPerRobotAndSeedWithinTheSharedErrors) {
    ratslam::sim::OdometryNoise shared;
    shared.vtrans_scale = 0.03;
    shared.vtrans_sigma = 0.01;
    shared.vrot_scale = 0.005;
    shared.vrot_bias = -0.02;  // a bound, whatever its sign
    shared.vrot_sigma = 0.015;
    double lowest_scale = 1, highest_scale = -1, lowest_bias = 1, highest_bias = -1;
    std::set<double> scales;
    for (std::uint64_t seed = 1; seed <= 50; ++seed) {
        for (const char* robot : {"A", "B", "C", "single"}) {
            const ratslam::sim::OdometryNoise own = ratslam::sim::own_wheels(shared, seed, robot);
            const ratslam::sim::OdometryNoise again = ratslam::sim::own_wheels(shared, seed, robot);
            EXPECT_EQ(own.vtrans_scale, again.vtrans_scale);
            EXPECT_EQ(own.vrot_bias, again.vrot_bias);
            EXPECT_LE(std::fabs(own.vtrans_scale), 0.03);
            EXPECT_LE(std::fabs(own.vrot_bias), 0.02);
            // The noise and the rotation's scale stay the scenario's.
            EXPECT_EQ(own.vtrans_sigma, shared.vtrans_sigma);
            EXPECT_EQ(own.vrot_scale, shared.vrot_scale);
            EXPECT_EQ(own.vrot_sigma, shared.vrot_sigma);
            lowest_scale = std::min(lowest_scale, own.vtrans_scale);
            highest_scale = std::max(highest_scale, own.vtrans_scale);
            lowest_bias = std::min(lowest_bias, own.vrot_bias);
            highest_bias = std::max(highest_bias, own.vrot_bias);
            scales.insert(own.vtrans_scale);
        }
    }
    // 200 draws: every robot and seed its own, spread over both signs.
    EXPECT_EQ(scales.size(), 200u);
    EXPECT_LT(lowest_scale, -0.025);
    EXPECT_GT(highest_scale, 0.025);
    EXPECT_LT(lowest_bias, -0.015);
    EXPECT_GT(highest_bias, 0.015);
    // A scenario without the error gives its robots none.
    ratslam::sim::OdometryNoise exact;
    const ratslam::sim::OdometryNoise own = ratslam::sim::own_wheels(exact, 7, "A");
    EXPECT_EQ(own.vtrans_scale, 0.0);
    EXPECT_EQ(own.vrot_bias, 0.0);
}

TEST(Scenarios, AliasedWorldRepeatsItsTextures) {
    Scenario sc;
    ASSERT_TRUE(build_scenario("aliased", 1, sc));
    // Two poses 3 m apart along the south corridor (one texture period) see the
    // same walls: their noise-free, evenly lit images are nearly identical,
    // whereas poses 1 m apart are not.
    CameraModel cam = sc.camera;
    cam.pixel_noise = 0.0;
    Lighting flat;
    flat.directional = 0.0;
    auto diff = [&](double x1, double x2) {
        const Image i1 = render(sc.world, cam, flat, x1, 5.5, 0.0, 1);
        const Image i2 = render(sc.world, cam, flat, x2, 5.5, 0.0, 1);
        double d = 0;
        for (std::size_t k = 0; k < i1.pixels.size(); ++k) d += std::fabs(i1.pixels[k] - double(i2.pixels[k]));
        return d / static_cast<double>(i1.pixels.size());
    };
    // Along the north corridor heading east, its poster (x 3 to 4 m) behind.
    const double same = diff(5.0, 8.0);
    const double other = diff(5.0, 6.0);
    EXPECT_LT(same, 6.0);
    EXPECT_GT(other, 2.0 * same);
}
