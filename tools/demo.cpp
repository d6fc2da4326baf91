#include "demo.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fleet.hpp"
#include "format.hpp"
#include "merge_maps.hpp"
#include "plot_map.hpp"
#include "ratslam_eval/cli.hpp"
#include "ratslam_eval/evaluate.hpp"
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
        "  Brain-to-brain mapping on a simulated scenario (default: lab): robots A and B map\n"
        "  their parts; B maps on from A's map and merges where it sees A's places (sequential\n"
        "  session), A's and B's own maps are merged offline, and A and B map at the same\n"
        "  time sharing deltas (fleet); the merged maps are evaluated against the ground truth beside the single robot that drives the whole\n"
        "  route, and plotted. With --robot NAME (or a scenario without robots A and B), one\n"
        "  recording is mapped, evaluated and plotted instead. Everything lands in DIR\n"
        "  (default: out/demo).\n",
        f);
}

void step(const std::string& what) {
    std::printf("== %s\n", what.c_str());
    std::fflush(stdout);
}

int replay_into(const std::string& dataset, const std::string& out, std::uint16_t robot_id,
                const std::string& shared = {}, ReplaySummary* summary = nullptr) {
    ReplayOptions o;
    o.dataset = dataset;
    o.out_dir = out;
    o.robot_id = robot_id;
    o.shared_map = shared;
    o.quiet = true;
    o.progress = false;
    return run_replay(o, summary);
}

// The map over its experiences, each robot's against its own truth.
eval::ExperienceEval evaluate_map(const std::string& result, const std::string& truth,
                                  const std::map<std::int64_t, std::filesystem::path>& others) {
    eval::EvalOptions options;
    options.robot_truths = others;
    return eval::evaluate(result, truth, options).experience_map;
}

double own_part(const eval::ExperienceEval& e, std::int64_t robot) {
    for (const auto& r : e.robots)
        if (r.robot == robot) return r.rmse_own;
    return -1.0;
}

std::string experience_name(const GlobalId& id) { return std::to_string(id.robot) + ":" + std::to_string(id.seq); }

// A merged map's figures for a caption: experiences, RMSE and the change on the single robot's.
std::string figures(const eval::ExperienceEval& e, double single) {
    return fmt("%zu exp., %.3f m (%+.0f%%)", e.experiences, e.ate_se2.position.rmse,
               100.0 * (e.ate_se2.position.rmse / single - 1.0));
}

// The experience of the base map where the offline merge joined (merge.json), or "".
std::string offline_merge_place(const std::string& dir) {
    std::ifstream in(dir + "/merge.json");
    const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
    if (!j.is_object() || !j.contains("base_experience")) return {};
    const auto& e = j["base_experience"];
    if (!e.is_array() || e.size() != 2 || !e[0].is_number_unsigned() || !e[1].is_number_unsigned()) return {};
    return std::to_string(e[0].get<unsigned>()) + ":" + std::to_string(e[1].get<unsigned>());
}

struct SheetMaps {
    std::string a, seq, off, fleet_a, single;
    eval::ExperienceEval e_a, e_seq, e_off, e_fleet, e_single;
};

// The merge step by step, as the thesis's figures 20 to 27 show it: (a) A's map,
// (b) B's own map at the frame its views matched A's, (c) the two merged then,
// (d) after B mapped on; beside them the single robot, the offline merge and the
// fleet (figure 28's comparison). The diamond is the experience of the merge's join.
int plot_sheet(const std::filesystem::path& png, const std::string& scenario, const SheetMaps& m,
               const ReplaySummary& session, const FleetSummary& fleet) {
    const double s = m.e_single.ate_se2.position.rmse;
    std::vector<std::string> args = {"plot", m.a, "--caption",
                                     fmt("(a) robot A's map: %zu exp., %.3f m", m.e_a.experiences,
                                         m.e_a.ate_se2.position.rmse)};
    const std::string joined = experience_name(session.merge.peer_experience);
    if (session.merged) {
        const auto frame = static_cast<unsigned long long>(session.merge.frame);
        args.insert(args.end(), {m.seq + "/merge-own.rsm", "--caption",
                                 fmt("(b) robot B's own map when it merged, at its frame %llu", frame),
                                 m.seq + "/merge-shared.rsm", "--caption",
                                 fmt("(c) merged at B's frame %llu (%u joins)", frame, session.merge.joins), "--mark",
                                 joined});
    }
    args.insert(args.end(), {m.seq, "--caption", "(d) after B mapped on: " + figures(m.e_seq, s)});
    if (session.merged) args.insert(args.end(), {"--mark", joined});
    args.insert(args.end(), {m.single, "--caption", fmt("(e) one robot, whole route: %zu exp., %.3f m",
                                                      m.e_single.experiences, s)});
    args.insert(args.end(), {m.off, "--caption", "(f) merged offline: " + figures(m.e_off, s)});
    if (const std::string place = offline_merge_place(m.off); !place.empty()) args.insert(args.end(), {"--mark", place});
    args.insert(args.end(), {m.fleet_a, "--caption", "(g) fleet, A's map: " + figures(m.e_fleet, s)});
    if (!fleet.robots.empty() && !fleet.robots[0].merges.empty())
        args.insert(args.end(), {"--mark", experience_name(fleet.robots[0].merges[0].own_experience)});
    args.insert(args.end(), {"-o", png.string(), "--columns", "4", "--title",
                             "Brain-to-brain mapping: " + scenario + ", robots A and B (RMSE over the experiences, "
                             "change on the single robot's)"});
    return call(plot_main, args);
}

// The same merge in the robots' pose cells, as the thesis's figures 21 and 22 show
// it: each experience where it was made in its robot's pose cells. The sequential
// merge moves B's by f into A's cells; in the fleet each robot keeps its own pose
// cells and holds its peer's moved into them.
int plot_pose_cell_sheet(const std::filesystem::path& png, const std::string& scenario, const SheetMaps& m,
                         const ReplaySummary& session, const std::string& fleet_b) {
    std::vector<std::string> args = {"plot", m.a, "--caption", "(a) robot A's pose cells"};
    if (session.merged) {
        const auto frame = static_cast<unsigned long long>(session.merge.frame);
        args.insert(args.end(), {m.seq + "/merge-own.rsm", "--caption",
                                 fmt("(b) robot B's own, when it merged (frame %llu)", frame), m.seq + "/merge-shared.rsm",
                                 "--caption", "(c) merged: B's moved by f into A's", "--mark",
                                 experience_name(session.merge.peer_experience)});
    }
    args.insert(args.end(), {m.fleet_a, "--caption", "(d) fleet: robot A's, B's moved into them", fleet_b, "--caption",
                             "(e) fleet: robot B's own, A's moved into them", m.single, "--caption",
                             "(f) one robot, whole route", "--pose-cells", "--columns", "3", "-o", png.string(),
                             "--title", "Brain-to-brain mapping: " + scenario + ", the experiences in the pose cells"});
    return call(plot_main, args);
}

int plot(const std::string& result, const std::string& png, const std::string& title,
         const std::string& truth = {}) {
    std::vector<std::string> args = {"plot", result, "-o", png, "--title", title};
    if (!truth.empty()) args.insert(args.end(), {"--truth", truth});
    return call(eval::plot_main, args);
}

// Robots A and B of a scenario: map, merge both ways, evaluate, plot.
int brain_to_brain(const std::filesystem::path& root, const std::string& scenario) {
    const std::string data = (root / "data").string();
    const std::string a = data + "/A", b = data + "/B", single = data + "/single";
    const std::string map_a = (root / "map-A").string(), map_b = (root / "map-B").string();
    const std::string seq = (root / "map-AB-sequential").string(), off = (root / "map-AB-offline").string();
    const std::string map_single = (root / "map-single").string();
    step("map robot A (" + a + "), robot B (" + b + ") and the single robot of the whole route");
    if (int rc = replay_into(a, map_a, 0); rc != 0) return rc;
    if (int rc = replay_into(b, map_b, 1); rc != 0) return rc;
    if (int rc = replay_into(single, map_single, 0); rc != 0) return rc;
    step("sequential session: robot B maps on from robot A's map and merges into it");
    ReplaySummary session;
    if (int rc = replay_into(b, seq, 1, map_a + "/map.rsm", &session); rc != 0) return rc;
    if (session.merged)
        std::printf("B merged into A's map at its frame %llu (t %.2f s, at %.2f, %.2f in A's frame): %u consistent "
                    "matches, %u joins, %u matches rejected\n",
                    static_cast<unsigned long long>(session.merge.frame), session.merge.t, session.merge.own_x,
                    session.merge.own_y, session.merge.evidence, session.merge.joins, session.merge_rejected);
    else
        std::printf("B found no consistent run of matches on A's map: no merge\n");
    step("offline merge of A's and B's own maps");
    if (int rc = call(merge_main, {"merge", map_a + "/map.rsm", map_b + "/map.rsm", "--out-dir", off, "--config",
                                   map_a + "/config.toml"});
        rc != 0)
        return rc;

    step("fleet: A and B map at the same time, sharing deltas, and merge on the fly");
    FleetOptions fo;
    fo.datasets = {a, b};
    fo.out_dir = (root / "fleet").string();
    fo.quiet = true;
    FleetSummary fleet;
    if (int rc = run_fleet(fo, &fleet); rc != 0) return rc;
    for (const FleetRobotSummary& r : fleet.robots)
        for (const FleetMerge& m : r.merges)
            std::printf("robot %s merged robot %u at its frame %llu (t %.2f s) on %s; %u of the peer's places agree, "
                        "%u disagree\n",
                        r.name.c_str(), m.peer, static_cast<unsigned long long>(m.frame), m.t,
                        m.via == r.id ? "its own evidence" : "its peer's merge event", m.overlap_agreeing,
                        m.overlap_disagreeing);
    std::printf("both robots hold %s structure\n", fleet.converged ? "the same" : "a different");
    const std::string fleet_a = (root / "fleet" / "A").string();

    step("evaluate: every experience against its robot's ground truth, one alignment per map");
    const eval::ExperienceEval e_single = evaluate_map(map_single, single, {});
    const eval::ExperienceEval e_a = evaluate_map(map_a, a, {});
    const eval::ExperienceEval e_seq = evaluate_map(seq, b, {{0, a}});
    const eval::ExperienceEval e_off = evaluate_map(off, a, {{1, b}});
    const eval::ExperienceEval e_fleet = evaluate_map(fleet_a, a, {{1, b}});
    const double s = e_single.ate_se2.position.rmse;
    std::printf("  %-34s %12s %10s %12s\n", "map", "experiences", "rmse (m)", "vs single");
    auto row = [&](const char* name, const eval::ExperienceEval& e) {
        std::printf("  %-34s %12zu %10.3f %+11.0f%%\n", name, e.experiences, e.ate_se2.position.rmse,
                    100.0 * (e.ate_se2.position.rmse / s - 1.0));
    };
    row("single robot, whole route", e_single);
    row("A and B, sequential session", e_seq);
    row("A and B, offline merge", e_off);
    row("A and B at the same time (fleet)", e_fleet);
    std::printf("  robot A's part, aligned alone: %.3f m in A's map, %.3f m sequential, %.3f m offline, %.3f m fleet\n",
                e_a.ate_se2.position.rmse, own_part(e_seq, 0), own_part(e_off, 0), own_part(e_fleet, 0));

    step("plot");
    if (int rc = plot(map_single, (root / "map-single.png").string(),
                      "RatSLAM: " + scenario + ", one robot, whole route", single);
        rc != 0)
        return rc;
    if (int rc = plot(seq, (root / "map-AB-sequential.png").string(),
                      "Brain-to-brain: " + scenario + ", B mapped on from A's map");
        rc != 0)
        return rc;
    if (int rc = plot(off, (root / "map-AB-offline.png").string(),
                      "Brain-to-brain: " + scenario + ", A's and B's maps merged offline");
        rc != 0)
        return rc;
    if (int rc = plot(fleet_a, (root / "map-AB-fleet.png").string(),
                      "Brain-to-brain: " + scenario + ", A and B at the same time (A's map)");
        rc != 0)
        return rc;
    const SheetMaps sheet{map_a, seq, off, fleet_a, map_single, e_a, e_seq, e_off, e_fleet, e_single};
    if (int rc = plot_sheet(root / "brain-to-brain.png", scenario, sheet, session, fleet); rc != 0) return rc;
    if (int rc = plot_pose_cell_sheet(root / "pose-cells.png", scenario, sheet, session,
                                      (root / "fleet" / "B").string());
        rc != 0)
        return rc;
    step("done: " + root.string());
    return 0;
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
    if (robot.empty() && std::filesystem::exists(root / "data" / "B") && std::filesystem::exists(root / "data" / "single"))
        return brain_to_brain(root, scenario);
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
    if (const int rc = call(eval_main, {"eval", result, "--truth", dataset, "--json", result + "/eval.json"}); rc != 0)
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
