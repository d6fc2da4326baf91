// Issue "simulated worlds": for each multi-robot scenario, the single robot that
// drives the whole route makes a map whose trajectory error is well below the
// odometry-only error, and its loop closures are right.
#include <ostream>
#include <string>

#include <gtest/gtest.h>

#include "tool_test_util.hpp"

namespace ratslam::tools_test {
namespace {

struct ScenarioBound {
    const char* name;
    double max_ratio;      // map ATE / odometry ATE (SE(2)-aligned RMSE)
    double min_precision;  // of the loop closures, against the ground truth
};

void PrintTo(const ScenarioBound& b, std::ostream* os) { *os << b.name << " (map/odometry < " << b.max_ratio << ", precision >= " << b.min_precision << ")";
}

class ScenarioMap : public ::testing::TestWithParam<ScenarioBound> {};

TEST_P(ScenarioMap, SingleRobotMapIsWellBelowOdometry) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build; the sanitizer build runs the same code "
                    "(the -O0 and -O3 maps are bit-identical, checked by .ci/run)";
#endif
    const ScenarioBound b = GetParam();
    TempDir t;
    const fs::path logs = t / "logs";
    RunResult r = run_ratslam({"sim", b.name, "--out", (t / "sim").string(), "--seed", "1"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const fs::path dataset = t / "sim" / "single";
    r = run_ratslam({"replay", dataset.string(), "--out", (t / "map").string(), "--no-progress", "--quiet"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const fs::path json = t / "eval.json";
    r = run_ratslam({"eval", (t / "map").string(), "--truth", dataset.string(), "--json", json.string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json e = read_json(json);
    ASSERT_TRUE(e.is_object()) << read_text(json);
    const double map_ate = e.at("map").at("ate_se2").at("rmse").get<double>();
    const double odo_ate = e.at("odometry").at("ate_se2").at("rmse").get<double>();
    RecordProperty("map_ate_se2_rmse", std::to_string(map_ate));
    RecordProperty("odometry_ate_se2_rmse", std::to_string(odo_ate));
    EXPECT_GT(odo_ate, 0.5) << "the scenario's odometry should drift noticeably";
    EXPECT_LT(map_ate, b.max_ratio * odo_ate) << b.name << ": map " << map_ate << " m, odometry " << odo_ate << " m";
    const unsigned claimed = e.at("counts").at("loop_closures").get<unsigned>();
    EXPECT_GE(claimed, 1u) << "no loop closure";
    const unsigned correct = e.at("loop_closures").at("correct").get<unsigned>();
    RecordProperty("closures_correct", std::to_string(correct) + " of " + std::to_string(claimed));
    EXPECT_GE(correct, b.min_precision * claimed) << "wrong loop closures: " << correct << " of " << claimed << " correct";
}

// Seed 1 gives (map / odometry): circle 0.09 / 1.09 m, lab 0.21 / 1.28 m,
// roads 0.99 / 1.88 m, all closures correct; aliased 0.97 / 3.43 m with 11 of 12
// closures correct (its loop-closure gate refuses the aliased ones it can tell:
// see the README for the spread over seeds).
INSTANTIATE_TEST_SUITE_P(Thesis, ScenarioMap,
                         ::testing::Values(ScenarioBound{"circle", 0.25, 1.0}, ScenarioBound{"lab", 0.3, 1.0},
                                           ScenarioBound{"roads", 0.6, 1.0}, ScenarioBound{"aliased", 0.4, 0.8}),
                         [](const ::testing::TestParamInfo<ScenarioBound>& p) { return std::string(p.param.name); });

}  // namespace
}  // namespace ratslam::tools_test
