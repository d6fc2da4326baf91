#include "demo.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "ratslam_eval/cli.hpp"
#include "ratslam_sim/scenarios.hpp"
#include "replay.hpp"

namespace ratslam::tools {

namespace {

// Calls another sub-command's entry point with the given arguments.
int call(int (*entry)(int, char**), std::vector<std::string> args) {
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    return entry(static_cast<int>(args.size()), argv.data());
}

void usage(std::FILE* f) {
    std::fputs(
        "usage: ratslam demo [--scenario NAME] [--robot NAME] [--out DIR] [--seed N]\n"
        "  Simulates the scenario (default: lab), maps one robot's recording (default: the\n"
        "  single robot that drives the whole route), evaluates the map against the\n"
        "  ground truth and plots it. Everything lands in DIR (default: out/demo).\n",
        f);
}

}  // namespace

int demo_main(int argc, char** argv) {
    std::string scenario = "lab", robot, out = "out/demo", seed = "1";
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        const bool has_value = i + 1 < argc;
        if (a == "-h" || a == "--help") {
            usage(stdout);
            return 0;
        } else if (a == "--scenario" && has_value) {
            scenario = argv[++i];
        } else if (a == "--robot" && has_value) {
            robot = argv[++i];
        } else if (a == "--out" && has_value) {
            out = argv[++i];
        } else if (a == "--seed" && has_value) {
            seed = argv[++i];
        } else {
            std::fprintf(stderr, "ratslam demo: unexpected argument '%s'\n", a.c_str());
            usage(stderr);
            return 2;
        }
    }
    char* end = nullptr;
    const unsigned long long seed_value = std::strtoull(seed.c_str(), &end, 10);
    if (end == seed.c_str() || *end != '\0') {
        std::fprintf(stderr, "ratslam demo: --seed expects a number, got '%s'\n", seed.c_str());
        return 2;
    }
    const std::filesystem::path root(out);
    const std::string data = (root / "data").string();
    std::string error;
    bool unknown = false;
    std::printf("== simulate '%s' (seed %llu) into %s\n", scenario.c_str(), seed_value, data.c_str());
    std::fflush(stdout);
    if (!sim::generate(scenario, data, seed_value, &error, &unknown)) {
        std::fprintf(stderr, "ratslam demo: %s\n", error.c_str());
        return unknown ? 2 : 1;
    }
    if (robot.empty()) robot = std::filesystem::exists(root / "data" / "single") ? "single" : "A";
    const std::string dataset = (root / "data" / robot).string();
    const std::string result = (root / ("map-" + robot)).string();

    std::printf("== replay %s\n", dataset.c_str());
    std::fflush(stdout);
    ReplayOptions o;
    o.dataset = dataset;
    o.out_dir = result;
    if (const int rc = run_replay(o); rc != 0) return rc;

    std::printf("== evaluate %s against %s\n", result.c_str(), dataset.c_str());
    std::fflush(stdout);
    if (const int rc = call(eval::eval_main, {"eval", result, "--truth", dataset, "--json", result + "/eval.json"}); rc != 0)
        return rc;
    const std::string png = (root / ("map-" + robot + ".png")).string();
    std::printf("== plot %s\n", png.c_str());
    std::fflush(stdout);
    if (const int rc = call(eval::plot_main, {"plot", result, "-o", png, "--truth", dataset, "--title",
                                              "RatSLAM experience map: " + scenario + " / " + robot});
        rc != 0)
        return rc;
    std::printf("== done: %s\n", root.string().c_str());
    return 0;
}

}  // namespace ratslam::tools
