#include "ratslam_sim/cli.hpp"

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

#include "ratslam_sim/scenarios.hpp"

namespace ratslam::sim {

namespace {

void usage(std::ostream& os) {
    os << "usage: ratslam sim SCENARIO --out DIR [--seed N] [--compass-bias-deg ROBOT=DEG]... [--wheels shared|own]\n"
          "       ratslam sim --list\n"
          "Generates simulated datasets (frames, odometry, ground truth) into DIR/<robot>/.\n"
          "  --out DIR   output directory (replaced atomically)\n"
          "  --seed N    random seed, a non-negative integer (default 1)\n"
          "  --compass-bias-deg ROBOT=DEG  robot ROBOT's compass reads DEG degrees (-180 to 180)\n"
          "              off its true heading at every frame (repeatable; default none)\n"
          "  --wheels shared|own  every robot the scenario's wheel errors (shared, the default:\n"
          "              a scale error and a rotation bias of one sign for all) or each its own,\n"
          "              drawn within plus or minus those from the seed and its name (the\n"
          "              single robot on the first robot's wheels)\n"
          "  --list      list the scenarios\n";
}

int bad(const std::string& msg) {
    std::cerr << "ratslam sim: error: " << msg << "\n";
    usage(std::cerr);
    return 2;
}

bool parse_u64(const std::string& s, std::uint64_t& out) {
    if (s.empty() || s.size() > 20) return false;
    for (char c : s)
        if (c < '0' || c > '9') return false;
    errno = 0;
    char* end = nullptr;
    const unsigned long long v = std::strtoull(s.c_str(), &end, 10);
    if (errno != 0 || end == nullptr || *end != '\0') return false;
    out = static_cast<std::uint64_t>(v);
    return true;
}

// "NAME=DEG" with DEG a finite number of degrees in [-180, 180].
bool parse_compass_bias(const std::string& s, std::string& robot, double& rad) {
    const std::size_t eq = s.find('=');
    if (eq == 0 || eq == std::string::npos || eq + 1 == s.size()) return false;
    robot = s.substr(0, eq);
    const std::string deg = s.substr(eq + 1);
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(deg.c_str(), &end);
    if (errno != 0 || end == deg.c_str() || *end != '\0' || !std::isfinite(v) || std::fabs(v) > 180.0) return false;
    constexpr double kRadPerDeg = 3.141592653589793 / 180.0;
    rad = v * kRadPerDeg;
    return true;
}

}  // namespace

int cli_main(int argc, char** argv) {
    std::string scenario;
    std::string out;
    bool have_out = false;
    std::uint64_t seed = 1;
    bool list = false;
    RunOverrides overrides;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i] != nullptr ? argv[i] : "";
        auto value = [&](const std::string& opt, std::string& v) {
            if (a.size() > opt.size() && a.compare(0, opt.size() + 1, opt + "=") == 0) {
                v = a.substr(opt.size() + 1);
                return true;
            }
            if (i + 1 >= argc) return false;
            v = argv[++i];
            return true;
        };
        if (a == "--help" || a == "-h") {
            usage(std::cout);
            return 0;
        } else if (a == "--list") {
            list = true;
        } else if (a == "--out" || a.rfind("--out=", 0) == 0) {
            if (!value("--out", out)) return bad("--out needs a directory");
            if (out.empty()) return bad("--out needs a non-empty directory");
            have_out = true;
        } else if (a == "--seed" || a.rfind("--seed=", 0) == 0) {
            std::string v;
            if (!value("--seed", v)) return bad("--seed needs a value");
            if (!parse_u64(v, seed)) return bad("--seed: '" + v + "' is not a non-negative integer");
        } else if (a == "--compass-bias-deg" || a.rfind("--compass-bias-deg=", 0) == 0) {
            std::string v, robot;
            double bias = 0.0;
            if (!value("--compass-bias-deg", v)) return bad("--compass-bias-deg needs ROBOT=DEG");
            if (!parse_compass_bias(v, robot, bias))
                return bad("--compass-bias-deg: '" + v + "' is not ROBOT=DEG with DEG from -180 to 180");
            overrides.compass_bias.emplace_back(robot, bias);
        } else if (a == "--wheels" || a.rfind("--wheels=", 0) == 0) {
            std::string v;
            if (!value("--wheels", v)) return bad("--wheels needs shared or own");
            if (!parse_wheels(v, &overrides.own_wheels)) return bad("--wheels: '" + v + "' is neither shared nor own");
        } else if (!a.empty() && a[0] == '-') {
            return bad("unknown option '" + a + "'");
        } else if (scenario.empty()) {
            scenario = a;
        } else {
            return bad("unexpected argument '" + a + "'");
        }
    }
    if (list) {
        for (const ScenarioInfo& s : list_scenarios()) std::cout << s.name << "\t" << s.description << "\n";
        return 0;
    }
    if (scenario.empty()) return bad("missing SCENARIO (see --list)");
    if (!have_out) return bad("missing --out DIR");
    Scenario probe;
    if (!build_scenario(scenario, seed, probe)) {
        std::string known;
        for (const ScenarioInfo& s : list_scenarios()) known += " " + s.name;
        return bad("unknown scenario '" + scenario + "' (known:" + known + ")");
    }
    std::string error;
    if (!apply_overrides(probe, overrides, &error)) return bad(error);
    bool unknown = false;
    if (!generate(scenario, out, seed, &error, &unknown, overrides)) {
        std::cerr << "ratslam sim: error: " << error << "\n";
        return unknown ? 2 : 1;
    }
    std::cout << "ratslam sim: wrote scenario '" << scenario << "' (seed " << seed << ") to " << out << "\n";
    return 0;
}

}  // namespace ratslam::sim
