#include "demo.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_args.hpp"
#include "demo_figures.hpp"
#include "fleet.hpp"
#include "format.hpp"
#include "merge_maps.hpp"
#include "plot_map.hpp"
#include "ratslam_eval/cli.hpp"
#include "ratslam_eval/evaluate.hpp"
#include "ratslam_io/files.hpp"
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
        "usage: ratslam demo [--scenario NAME] [--robot NAME] [--out DIR] [--seed N | --seeds LIST]\n"
        "                    [--set KEY=VALUE]... [--wheels shared|own]\n"
        "  Brain-to-brain mapping on a simulated scenario (default: lab): robots A and B map\n"
        "  their parts; B maps on from A's map and merges where it sees A's places (sequential\n"
        "  session), A's and B's own maps are merged offline, and A and B map at the same\n"
        "  time sharing deltas (fleet). The merged maps are evaluated against the ground truth\n"
        "  beside the single robot that drives the whole route, and plotted: each merged map,\n"
        "  and the merges step by step in brain-to-brain.png, pose-cells.png (the pose cells\n"
        "  seen obliquely) and fleet.png. A mode that finds no shared place says so. With\n"
        "  --robot NAME (or a scenario without robots A and B), one recording is mapped,\n"
        "  evaluated and plotted instead. Everything lands in DIR (default: out/demo), the\n"
        "  brain-to-brain figures also in DIR/demo.json.\n"
        "  --set KEY=VALUE  a configuration key over every dataset's config.ini (repeatable;\n"
        "                e.g. --set exp_settle_frames=0, to see what a parameter does)\n"
        "  --wheels shared|own  the simulated robots' wheel errors: the scenario's for every\n"
        "                robot (shared, the default) or each robot its own (ratslam sim --help)\n"
        "  --seeds LIST  the brain-to-brain job once per seed (N, N-M or N,M,...; at most 100),\n"
        "                each into DIR/seed-N, then a table of all: per mode, how many seeds\n"
        "                merged, came within 10% of the single robot and corrected robot A's\n"
        "                part, and the median change (also in DIR/seeds.json)\n",
        f);
}

void step(const std::string& what) {
    std::printf("== %s\n", what.c_str());
    std::fflush(stdout);
}

// What the whole job runs on: the scenario, one robot of it (empty: all), and
// the settings over each dataset's config.ini.
struct DemoOptions {
    std::string scenario = "lab", robot;
    std::vector<std::string> settings;  // --set KEY=VALUE over each dataset's configuration
    sim::RunOverrides simulation;       // --wheels
};

int replay_into(const std::string& dataset, const std::string& out, std::uint16_t robot_id,
                const std::vector<std::string>& settings, const std::string& shared = {},
                ReplaySummary* summary = nullptr) {
    ReplayOptions o;
    o.dataset = dataset;
    o.settings = settings;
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

// One way of sharing the two robots' maps, and what came of it.
struct Mode {
    std::string dir;      // its result (a merged map only if `merged`)
    bool merged = false;
    eval::ExperienceEval e;
};

struct DemoMaps {
    std::vector<std::string> settings;  // over each dataset's config.ini
    std::string a, b, single;  // the robots' own maps and the single robot's
    eval::ExperienceEval e_a, e_b, e_single;
    Mode seq, off, fleet;
    std::string fleet_b;       // the fleet's robot B
    eval::ExperienceEval e_fleet_b;
    ReplaySummary session;
    FleetSummary fleet_run;
};

// Panels of a sheet, lettered in order: --caption "(x) ..." and marks.
class SheetArgs {
public:
    void add(const std::string& map, const std::string& caption, const std::string& mark = {}) {
        args_.insert(args_.end(), {map, "--caption", fmt("(%c) ", static_cast<char>('a' + panels_++)) + caption});
        if (!mark.empty()) args_.insert(args_.end(), {"--mark", mark});
    }
    int plot(const std::filesystem::path& png, const std::string& columns, const std::string& title,
             std::vector<std::string> extra = {}) {
        std::vector<std::string> args = {"plot"};
        args.insert(args.end(), args_.begin(), args_.end());
        args.insert(args.end(), extra.begin(), extra.end());
        args.insert(args.end(), {"--columns", columns, "-o", png.string(), "--title", title});
        return call(plot_main, args);
    }

private:
    std::vector<std::string> args_;
    int panels_ = 0;
};

std::string map_figures(const eval::ExperienceEval& e) {
    return fmt("%zu exp., %.3f m", e.experiences, e.ate_se2.position.rmse);
}

// The merge step by step, as the thesis's figures 20 to 27 show it: A's map,
// B's own map at the frame its views matched A's, the two merged then, after B
// mapped on; beside them the single robot, the offline merge and the fleet
// (figure 28's comparison). The diamond is the experience of the merge's join.
// A mode that did not merge has no panel; without a sequential merge B's own
// map stands beside A's.
int plot_sheet(const std::filesystem::path& png, const std::string& scenario, const DemoMaps& m) {
    const double s = m.e_single.ate_se2.position.rmse;
    SheetArgs sheet;
    sheet.add(m.a, "robot A's map: " + map_figures(m.e_a));
    if (m.seq.merged) {
        const auto frame = static_cast<unsigned long long>(m.session.merge.frame);
        const std::string joined = experience_name(m.session.merge.peer_experience);
        sheet.add(m.seq.dir + "/" + kMergeOwnMap, fmt("robot B's own map when it merged, at its frame %llu", frame));
        sheet.add(m.seq.dir + "/" + kMergeSharedMap,
                  fmt("merged at B's frame %llu (%u joins)", frame, m.session.merge.joins), joined);
        sheet.add(m.seq.dir, "after B mapped on: " + figures(m.seq.e, s), joined);
    } else {
        sheet.add(m.b, "robot B's map, no merge: " + map_figures(m.e_b));
    }
    sheet.add(m.single, "one robot, whole route: " + map_figures(m.e_single));
    if (m.off.merged) sheet.add(m.off.dir, "merged offline: " + figures(m.off.e, s), offline_merge_place(m.off.dir));
    if (m.fleet.merged)
        sheet.add(m.fleet.dir, "fleet, A's map: " + figures(m.fleet.e, s),
                  experience_name(m.fleet_run.robots[0].merges[0].own_experience));
    return sheet.plot(png, "4",
                      "Brain-to-brain mapping: " + scenario +
                          ", robots A and B (RMSE over the experiences, change on the single robot's)");
}

// The same merge in the robots' pose cells, as the thesis's figure 21 shows it:
// each experience where it was made in its robot's pose cells, seen obliquely
// with the heading upwards (so that all of f shows). The sequential
// merge moves B's by f into A's cells; in the fleet each robot keeps its own pose
// cells and holds its peer's moved into them.
int plot_pose_cell_sheet(const std::filesystem::path& png, const std::string& scenario, const DemoMaps& m) {
    SheetArgs sheet;
    sheet.add(m.a, "robot A's pose cells");
    if (m.seq.merged) {
        const auto frame = static_cast<unsigned long long>(m.session.merge.frame);
        sheet.add(m.seq.dir + "/" + kMergeOwnMap, fmt("robot B's own, when it merged (frame %llu)", frame));
        sheet.add(m.seq.dir + "/" + kMergeSharedMap, "merged: B's moved by f into A's",
                  experience_name(m.session.merge.peer_experience));
    } else {
        sheet.add(m.b, "robot B's own, no merge");
    }
    if (m.fleet.merged) {
        sheet.add(m.fleet.dir, "fleet: robot A's, B's moved into them");
        sheet.add(m.fleet_b, "fleet: robot B's own, A's moved into them");
    }
    sheet.add(m.single, "one robot, whole route");
    return sheet.plot(png, "3", "Brain-to-brain mapping: " + scenario + ", the experiences in the pose cells",
                      {"--pose-cells-3d"});
}

// What robot `robot`'s merge was made on, for the demo's lines and captions.
const char* merge_how(const FleetMerge& m, std::uint16_t robot) {
    if (m.via != robot) return "its peer's merge event";
    return m.at_rest ? "its own evidence, at rest (its map against the peer's)" : "its own evidence";
}

// The fleet's merges step by step: each robot's own map when it merged its peer
// and the two merged then (each in its own frame), both robots' maps at the end,
// and the single robot.
int plot_fleet_sheet(const std::filesystem::path& png, const std::string& scenario, const DemoMaps& m) {
    const double s = m.e_single.ate_se2.position.rmse;
    SheetArgs sheet;
    const std::string dirs[] = {m.fleet.dir, m.fleet_b};
    for (std::size_t i = 0; i < m.fleet_run.robots.size() && i < 2; ++i) {
        const FleetRobotSummary& r = m.fleet_run.robots[i];
        if (r.merges.empty()) continue;
        const FleetMerge& merge = r.merges.front();
        const auto frame = static_cast<unsigned long long>(merge.frame);
        const std::string how = std::string("on ") + merge_how(merge, r.id);
        sheet.add(dirs[i] + "/" + fleet_merge_map_name(merge.peer, false),
                  fmt("robot %s's own map at its frame %llu", r.name.c_str(), frame));
        sheet.add(dirs[i] + "/" + fleet_merge_map_name(merge.peer, true),
                  fmt("%s merged then, %s (%u joins)", r.name.c_str(), how.c_str(), merge.joins),
                  experience_name(merge.own_experience));
    }
    sheet.add(m.fleet.dir, "robot A's map at the end: " + figures(m.fleet.e, s));
    sheet.add(m.fleet_b, "robot B's map at the end: " + figures(m.e_fleet_b, s));
    sheet.add(m.single, "one robot, whole route: " + map_figures(m.e_single));
    return sheet.plot(png, "4",
                      "Brain-to-brain mapping: " + scenario +
                          ", robots A and B at the same time, each in its own frame (change on the single robot's)");
}

int plot(const std::string& result, const std::string& png, const std::string& title,
         const std::string& truth = {}) {
    std::vector<std::string> args = {"plot", result, "-o", png, "--title", title};
    if (!truth.empty()) args.insert(args.end(), {"--truth", truth});
    return call(eval::plot_main, args);
}

// The sequential session: B maps on from A's saved map.
int run_sequential(const std::string& b, const std::string& map_a, DemoMaps& m) {
    step("sequential session: robot B maps on from robot A's map and merges into it");
    if (int rc = replay_into(b, m.seq.dir, 1, m.settings, map_a + "/map.rsm", &m.session); rc != 0) return rc;
    m.seq.merged = m.session.merged;
    if (m.session.merged)
        std::printf("B merged into A's map %s frame %llu (t %.2f s, at %.2f, %.2f in A's frame): %u consistent "
                    "matches, %u joins (%u closing), %u matches rejected\n",
                    m.session.merge.at_rest ? "at rest after its last" : "at its",
                    static_cast<unsigned long long>(m.session.merge.frame), m.session.merge.t, m.session.merge.own_x,
                    m.session.merge.own_y, m.session.merge.evidence, m.session.merge.joins, m.session.merge.closing_joins,
                    m.session.merge_rejected);
    if (m.session.merged && m.session.meetings.joins > 0)
        std::printf("B met A's places again after merging: %u joins (%u closing, in %u closures)\n",
                    m.session.meetings.joins, m.session.meetings.closing_joins, m.session.meetings.closures);
    if (!m.session.merged)
        std::printf("B found no consistent run of matches on A's map: no merge\n");
    return 0;
}

// The offline merge of the two robots' own maps. Finding no shared place is an
// outcome (the maps stay apart), not a failure; an earlier run's merged map is
// removed so that nothing stale is shown.
int run_offline(const std::string& map_a, const std::string& map_b, const std::filesystem::path& root, DemoMaps& m) {
    step("offline merge of A's and B's own maps");
    const int rc = call(merge_main, {"merge", map_a + "/map.rsm", map_b + "/map.rsm", "--out-dir", m.off.dir,
                                     "--config", map_a + "/config.toml"});
    m.off.merged = rc == 0;
    if (rc == kMergeNoSharedPlace) {
        std::error_code ec;
        std::filesystem::remove_all(m.off.dir, ec);
        std::filesystem::remove(root / "map-AB-offline.png", ec);
        std::printf("no merge: the maps stay apart\n");
        return 0;
    }
    return rc;
}

// A and B at the same time, sharing only deltas.
int run_fleet_of_two(const std::string& a, const std::string& b, const std::filesystem::path& root, DemoMaps& m) {
    step("fleet: A and B map at the same time, sharing deltas, and merge on the fly");
    FleetOptions fo;
    fo.datasets = {a, b};
    fo.settings = m.settings;
    fo.out_dir = (root / "fleet").string();
    fo.quiet = true;
    if (int rc = run_fleet(fo, &m.fleet_run); rc != 0) return rc;
    for (const FleetRobotSummary& r : m.fleet_run.robots)
        for (const FleetMerge& fm : r.merges)
            std::printf("robot %s merged robot %u at its frame %llu (t %.2f s) on %s; %u of the peer's places agree, "
                        "%u disagree; %u joins (%u closing)\n",
                        r.name.c_str(), fm.peer, static_cast<unsigned long long>(fm.frame), fm.t,
                        merge_how(fm, r.id), fm.overlap_agreeing, fm.overlap_disagreeing, fm.joins, fm.closing_joins);
    for (const FleetRobotSummary& r : m.fleet_run.robots)
        if (r.meetings.joins > 0)
            std::printf("robot %s met its peers' places again after merging: %u joins (%u closing, in %u closures)\n",
                        r.name.c_str(), r.meetings.joins, r.meetings.closing_joins, r.meetings.closures);
    // Robot A's map is the one the figures show: merged once A holds B.
    m.fleet.merged = !m.fleet_run.robots.empty() && !m.fleet_run.robots[0].merges.empty();
    if (!m.fleet.merged) std::printf("no merge: each robot keeps its own map\n");
    std::printf("both robots hold %s structure\n", m.fleet_run.converged ? "the same" : "a different");
    return 0;
}

ModeFigures mode_figures(const Mode& mode) {
    ModeFigures f;
    f.merged = mode.merged;
    if (!mode.merged) return f;
    f.experiences = mode.e.experiences;
    f.rmse = mode.e.ate_se2.position.rmse;
    f.a_part = own_part(mode.e, 0);
    f.b_part = own_part(mode.e, 1);
    return f;
}

DemoFigures demo_figures(const std::string& scenario, unsigned long long seed, const DemoMaps& m) {
    DemoFigures d;
    d.scenario = scenario;
    d.seed = seed;
    d.single_experiences = m.e_single.experiences;
    d.single = m.e_single.ate_se2.position.rmse;
    d.a_alone = m.e_a.ate_se2.position.rmse;
    d.b_alone = m.e_b.ate_se2.position.rmse;
    d.sequential = mode_figures(m.seq);
    d.offline = mode_figures(m.off);
    d.fleet = mode_figures(m.fleet);
    return d;
}

void report(const DemoFigures& d) {
    std::printf("  %-34s %12s %10s %12s\n", "map", "experiences", "rmse (m)", "vs single");
    auto row = [&](const char* name, const ModeFigures& mode) {
        if (mode.merged)
            std::printf("  %-34s %12zu %10.3f %+11.0f%%\n", name, mode.experiences, mode.rmse,
                        100.0 * change_on_single(d, mode));
        else
            std::printf("  %-34s %12s\n", name, "no merge");
    };
    std::printf("  %-34s %12zu %10.3f\n", "single robot, whole route", d.single_experiences, d.single);
    row("A and B, sequential session", d.sequential);
    row("A and B, offline merge", d.offline);
    row("A and B at the same time (fleet)", d.fleet);
    std::string parts = fmt("  robot A's part, aligned alone: %.3f m in A's map", d.a_alone);
    for (const auto& [name, mode] : {std::pair<const char*, const ModeFigures*>{"sequential", &d.sequential},
                                     {"offline", &d.offline}, {"fleet", &d.fleet}})
        if (mode->merged) parts += fmt(", %.3f m %s", mode->a_part, name);
    std::printf("%s\n", parts.c_str());
    if (!d.sequential.merged && !d.offline.merged && !d.fleet.merged)
        std::printf("  no mode merged: no run of consistent matches of distinct views, so the maps stay apart\n");
}

// Each merged map on its own, and the sheets of the merges step by step. A
// mode that did not merge has no picture (an earlier run's is removed).
int plot_results(const std::filesystem::path& root, const std::string& scenario, const std::string& single,
                 const DemoMaps& m) {
    step("plot");
    std::error_code ec;
    if (int rc = plot(m.single, (root / "map-single.png").string(),
                      "RatSLAM: " + scenario + ", one robot, whole route", single);
        rc != 0)
        return rc;
    struct ModePlot {
        const Mode& mode;
        const char* png;
        const char* title;
    };
    for (const ModePlot& p : {ModePlot{m.seq, "map-AB-sequential.png", ", B mapped on from A's map"},
                              ModePlot{m.off, "map-AB-offline.png", ", A's and B's maps merged offline"},
                              ModePlot{m.fleet, "map-AB-fleet.png", ", A and B at the same time (A's map)"}}) {
        const std::filesystem::path png = root / p.png;
        if (!p.mode.merged) {
            std::filesystem::remove(png, ec);  // no merged map: no picture of one, nor an earlier run's
            continue;
        }
        if (int rc = plot(p.mode.dir, png.string(), "Brain-to-brain: " + scenario + p.title); rc != 0) return rc;
    }
    if (int rc = plot_sheet(root / "brain-to-brain.png", scenario, m); rc != 0) return rc;
    if (int rc = plot_pose_cell_sheet(root / "pose-cells.png", scenario, m); rc != 0) return rc;
    if (m.fleet.merged) {
        if (int rc = plot_fleet_sheet(root / "fleet.png", scenario, m); rc != 0) return rc;
    } else {
        std::filesystem::remove(root / "fleet.png", ec);
    }
    return 0;
}

// Robots A and B of a scenario: map, merge three ways, evaluate (`figures`,
// also written to ROOT/demo.json), plot.
int brain_to_brain(const std::filesystem::path& root, const DemoOptions& options, unsigned long long seed,
                   DemoFigures& figures) {
    const std::string& scenario = options.scenario;
    const std::string data = (root / "data").string();
    const std::string a = data + "/A", b = data + "/B", single = data + "/single";
    DemoMaps m;
    m.settings = options.settings;
    m.a = (root / "map-A").string();
    m.b = (root / "map-B").string();
    m.single = (root / "map-single").string();
    m.seq.dir = (root / "map-AB-sequential").string();
    m.off.dir = (root / "map-AB-offline").string();
    m.fleet.dir = (root / "fleet" / "A").string();
    m.fleet_b = (root / "fleet" / "B").string();
    step("map robot A (" + a + "), robot B (" + b + ") and the single robot of the whole route");
    if (int rc = replay_into(a, m.a, 0, m.settings); rc != 0) return rc;
    if (int rc = replay_into(b, m.b, 1, m.settings); rc != 0) return rc;
    if (int rc = replay_into(single, m.single, 0, m.settings); rc != 0) return rc;
    if (int rc = run_sequential(b, m.a, m); rc != 0) return rc;
    if (int rc = run_offline(m.a, m.b, root, m); rc != 0) return rc;
    if (int rc = run_fleet_of_two(a, b, root, m); rc != 0) return rc;

    step("evaluate: every experience against its robot's ground truth, one alignment per map");
    m.e_single = evaluate_map(m.single, single, {});
    m.e_a = evaluate_map(m.a, a, {});
    m.e_b = evaluate_map(m.b, b, {});
    if (m.seq.merged) m.seq.e = evaluate_map(m.seq.dir, b, {{0, a}});
    if (m.off.merged) m.off.e = evaluate_map(m.off.dir, a, {{1, b}});
    if (m.fleet.merged) {
        m.fleet.e = evaluate_map(m.fleet.dir, a, {{1, b}});
        m.e_fleet_b = evaluate_map(m.fleet_b, b, {{0, a}});
    }
    figures = demo_figures(scenario, seed, m);
    figures.wheels = sim::wheels_word(options.simulation.own_wheels);
    figures.settings = options.settings;
    report(figures);
    std::string error;
    if (!io::write_file_atomic((root / "demo.json").string(), figures_json(figures), error)) {
        std::fprintf(stderr, "ratslam demo: %s\n", error.c_str());
        return 1;
    }

    if (int rc = plot_results(root, scenario, single, m); rc != 0) return rc;
    step("done: " + root.string());
    return 0;
}

// One recording of a scenario: map, evaluate, plot.
int one_recording(const std::filesystem::path& root, const DemoOptions& options) {
    const std::string& scenario = options.scenario;
    std::string robot = options.robot;
    if (robot.empty()) robot = std::filesystem::exists(root / "data" / "single") ? "single" : "A";
    const std::string dataset = (root / "data" / robot).string();
    const std::string result = (root / ("map-" + robot)).string();

    std::printf("== replay %s\n", dataset.c_str());
    std::fflush(stdout);
    ReplayOptions o;
    o.dataset = dataset;
    o.out_dir = result;
    o.settings = options.settings;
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

// Simulates one seed of the scenario into ROOT/data and runs the job on it: the
// brain-to-brain one (`figures` filled) when the scenario has robots A and B and
// no robot is named, else one recording, unless `brain_only` (then exit 2 before
// mapping anything).
int run_seed(const std::filesystem::path& root, const DemoOptions& options, unsigned long long seed,
             DemoFigures& figures, bool brain_only) {
    const std::string& scenario = options.scenario;
    const std::string data = (root / "data").string();
    std::string error;
    bool unknown = false;
    std::printf("== simulate '%s' (seed %llu) into %s\n", scenario.c_str(), seed, data.c_str());
    std::fflush(stdout);
    if (!sim::generate(scenario, data, seed, &error, &unknown, options.simulation)) {
        std::fprintf(stderr, "ratslam demo: %s\n", error.c_str());
        return unknown ? 2 : 1;
    }
    const bool brain = options.robot.empty() && std::filesystem::exists(root / "data" / "B") &&
                       std::filesystem::exists(root / "data" / "single");
    if (brain) return brain_to_brain(root, options, seed, figures);
    if (brain_only) {
        std::fprintf(stderr, "ratslam demo: --seeds compares the brain-to-brain modes, and scenario '%s' has no "
                             "robots A and B\n",
                     scenario.c_str());
        return 2;
    }
    return one_recording(root, options);
}

// The brain-to-brain job once per seed, then all of them side by side.
int compare_seeds(const std::filesystem::path& root, const DemoOptions& options,
                  const std::vector<unsigned long long>& seeds) {
    const std::string& scenario = options.scenario;
    std::vector<DemoFigures> runs;
    for (const unsigned long long seed : seeds) {
        DemoFigures d;
        if (int rc = run_seed(root / fmt("seed-%llu", seed), options, seed, d, true); rc != 0) return rc;
        runs.push_back(d);
    }
    step(fmt("%zu seeds of '%s': experience-map RMSE (m), its change on the single robot's, robot A's part (m)",
             runs.size(), scenario.c_str()));
    print_seeds_table(stdout, runs);
    std::string error;
    if (!io::write_file_atomic((root / "seeds.json").string(), seeds_json(runs), error)) {
        std::fprintf(stderr, "ratslam demo: %s\n", error.c_str());
        return 1;
    }
    step("done: " + root.string());
    return 0;
}

}  // namespace

int demo_main(int argc, char** argv) {
    DemoOptions options;
    std::string out = "out/demo", seed = "1", seed_list;
    bool per_seed = false;
    const char* single_run_option = nullptr;  // --seed or --robot, which --seeds excludes
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        const bool has_value = i + 1 < argc;
        if (a == "-h" || a == "--help") {
            usage(stdout);
            return 0;
        } else if (a == "--scenario" && has_value) {
            options.scenario = argv[++i];
        } else if (a == "--robot" && has_value) {
            options.robot = argv[++i];
            single_run_option = "--robot";
        } else if (a == "--out" && has_value) {
            out = argv[++i];
        } else if (a == "--seed" && has_value) {
            seed = argv[++i];
            single_run_option = "--seed";
        } else if (a == "--set" && has_value) {
            if (!add_setting("demo", argv[++i], options.settings)) return 2;
        } else if (a == "--wheels" && has_value) {
            const std::string v = argv[++i];
            if (!sim::parse_wheels(v, &options.simulation.own_wheels)) {
                std::fprintf(stderr, "ratslam demo: --wheels expects shared or own, got '%s'\n", v.c_str());
                return 2;
            }
        } else if (a == "--seeds" && has_value) {
            seed_list = argv[++i];
            per_seed = true;
        } else {
            std::fprintf(stderr, "ratslam demo: unexpected argument '%s'\n", a.c_str());
            usage(stderr);
            return 2;
        }
    }
    const std::filesystem::path root(out);
    if (per_seed) {
        std::vector<unsigned long long> seeds;
        if (!parse_seed_list(seed_list, seeds)) {
            std::fprintf(stderr, "ratslam demo: --seeds expects N, N-M or N,M,... (distinct, at most %zu), got '%s'\n",
                         kMaxSeeds, seed_list.c_str());
            return 2;
        }
        if (single_run_option != nullptr) {
            std::fprintf(stderr, "ratslam demo: --seeds runs the brain-to-brain job per seed; drop %s\n",
                         single_run_option);
            return 2;
        }
        return compare_seeds(root, options, seeds);
    }
    unsigned long long seed_value = 0;
    if (!parse_count(seed, seed_value)) {
        std::fprintf(stderr, "ratslam demo: --seed expects a non-negative whole number, got '%s'\n", seed.c_str());
        return 2;
    }
    DemoFigures figures;
    return run_seed(root, options, seed_value, figures, false);
}

}  // namespace ratslam::tools
