#include "merge_maps.hpp"

#include "cli_args.hpp"
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "plot_map.hpp"
#include "ratslam/angles.hpp"
#include "replay.hpp"
#include "ratslam/map_file.hpp"
#include "ratslam_io/config.hpp"
#include "format.hpp"
#include "ratslam_io/files.hpp"

namespace ratslam::tools {

namespace {

namespace fs = std::filesystem;

}  // namespace

bool merge_offline(Robot& base, const Robot& other, const Params& params, const MergeEvidenceParams& evidence,
                   int relax_loops, OfflineMergeReport& report, std::string& error) {
    error.clear();
    report = OfflineMergeReport{};
    report.base_robot = base.id();
    report.other_robot = other.id();
    SharedMap& a = base.map();
    const SharedMap& b = other.map();
    const LocalView matcher(params.lv, base.local_view().image_width(), base.local_view().image_height());
    // B's experiences in the order B made them stand for B's frames.
    std::vector<MergeCandidate> candidates;
    for (std::uint32_t e = 0; e < b.experiences().size(); ++e) {
        MergeCandidate c;
        if (experience_candidate(matcher, a, b, e, params, evidence, c)) candidates.push_back(c);
    }
    report.candidates = static_cast<std::uint32_t>(candidates.size());
    MergeEvidence run(evidence);
    const bool ready = find_run(candidates, run);
    report.rejected = run.inconsistent();
    if (!ready) return false;

    const MergeCandidate& m = run.latest();
    const std::uint32_t a_experience = a.templates().info(m.peer_template).first_experience;
    report.base_template = a.templates().info(m.peer_template).id;
    report.other_template = b.templates().info(m.own_template).id;
    report.base_experience = a.experiences().experience(a_experience).id;
    report.other_experience = b.experiences().experience(m.own_experience).id;
    report.base_x = a.experiences().experience(a_experience).x;
    report.base_y = a.experiences().experience(a_experience).y;
    report.base_t = a.experiences().experience(a_experience).t_created;
    report.other_t = b.experiences().experience(m.own_experience).t_created;
    report.evidence = static_cast<std::uint32_t>(run.count());
    report.transform = m.transform;
    if (!merge_into(a, b, m.peer_template, m.own_template, m.own_experience, a_experience, m.transform,
                    report.result, error))
        return false;
    report.joins = 1 + add_consistent_joins(a, candidates, run, m, report.result);
    std::vector<MapClosure> closures;
    report.joins += add_closing_joins(a, candidates, evidence, m, report.result, closures);
    for (const MapClosure& c : closures) {
        const Experience& at = a.experiences().experience(c.peer_experience);
        OfflineMergeReport::Closure r;
        r.other_experience = b.experiences().experience(c.own_experience).id;
        r.base_experience = at.id;
        r.base_x = at.x;
        r.base_y = at.y;
        r.base_t = at.t_created;
        r.other_t = b.experiences().experience(c.own_experience).t_created;
        r.joins = c.joins;
        r.transform = c.transform;
        report.closures.push_back(r);
    }
    report.relax_passes = a.experiences().relax_shared_until_settled(
        relax_loops, std::max(relax_loops, kMaxRelaxPasses), parallel_link_counts(a.experiences()));
    // The merged map is at rest: solved as a robot's at rest is.
    report.solve = solve_at_rest(a.experiences(), params.em);
    report.merged = true;
    report.templates = a.templates().size();
    report.experiences = a.experiences().size();
    report.links = a.experiences().link_count();
    return true;
}

namespace {

void usage(std::FILE* f) {
    std::fputs(
        "usage: ratslam merge A.map B.map -o AB.map [--config FILE] [--set KEY=VALUE]... [--merge-matches N] [--relax N]\n"
        "                     [--compass-deg D] [--json FILE] [--out-dir DIR] [--quiet]\n"
        "  Merges robot B's map into robot A's (brain-to-brain mapping, thesis 3.3.2) after\n"
        "  finding the place they share: B's experiences, in the order B made them, are\n"
        "  matched against A's templates, and a run of N distinct matches (--merge-matches,\n"
        "  default 5) whose map transforms agree is needed; a single or inconsistent match\n"
        "  never merges. Every match that agrees with the merge is joined too, and so is\n"
        "  every further run of N matches that agree among themselves but not with it\n"
        "  (B back on A's places after both drifted: a loop closure between the maps).\n"
        "  AB.map is in A's frame and holds A's robot state (pose cells).\n"
        "  --config  the configuration the maps were made with; default config.toml (or\n"
        "            config.ini) beside A.map, as `ratslam replay --out` leaves it\n"
        "  --set KEY=VALUE  a configuration key over the configuration (repeatable; any key of\n"
        "            docs/configuration.md, e.g. --set exp_settle_frames=0)\n"
        "  --compass-deg D  a match of templates learned facing more than D degrees apart, by\n"
        "            the robots' compasses, is no evidence (default 45; 0: off)\n"
        "  --relax   relaxation passes over the joined graph: at least N (default 1000),\n"
        "            then on until the map has settled (at most 100000); the two links of a\n"
        "            step both robots drove (between the same two places) share one link's\n"
        "            correction\n"
        "  --json    the merge's evidence and transforms as JSON\n"
        "  --out-dir also write DIR/{map.rsm, experiences.csv, links.csv, summary.json,\n"
        "            merge.json, config.toml} for\n"
        "            `ratslam eval DIR --truth A_DATASET --truth-of ID=B_DATASET` and plot\n"
        "  Exit status: 0 merged, 1 bad input, 2 bad arguments, 3 no shared place found\n"
        "  (nothing written).\n",
        f);
}

std::string config_beside(const std::string& map_path) {
    const fs::path dir = fs::path(map_path).parent_path();
    std::error_code ec;
    for (const char* name : {"config.toml", "config.ini"}) {
        const fs::path p = dir / name;
        if (fs::is_regular_file(p, ec)) return p.string();
    }
    return {};
}

// Loads a map file into a new engine with `params`' matching settings and
// capacities for `extra` more of everything (what the merge will add).
std::unique_ptr<Engine> load_map(const std::string& path, const std::string& bytes, const MapInfo& own,
                                 Params params, const MapInfo& extra, int& width, int& height, std::string& error) {
    Params structural;
    if (!params_for_map_file(bytes, structural, width, height, error)) {
        error = path + ": " + error;
        return nullptr;
    }
    params.lv.vt_max_templates = std::max(params.lv.vt_max_templates, own.templates + extra.templates + 1);
    params.em.exp_max_experiences = std::max(params.em.exp_max_experiences, own.experiences + extra.experiences + 1);
    params.em.exp_max_links = std::max(params.em.exp_max_links, own.links + extra.links + 2);
    auto engine = std::make_unique<Engine>(params, own.robot, width, height);
    if (!decode_map(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), engine->robot(), width, height,
                    error)) {
        error = path + ": " + error;
        return nullptr;
    }
    return engine;
}

bool read_info(const std::string& path, std::string& bytes, MapInfo& info, std::string& error) {
    if (!io::read_file(path, bytes, error)) return false;
    if (!read_map_info(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), info, error)) {
        error = path + ": " + error;
        return false;
    }
    return true;
}

std::string report_json(const OfflineMergeOptions& o, const OfflineMergeReport& r) {
    nlohmann::ordered_json j;
    j["base"] = o.base_map;
    j["other"] = o.other_map;
    j["merged"] = r.merged;
    j["base_robot"] = r.base_robot;
    j["other_robot"] = r.other_robot;
    j["candidates"] = r.candidates;
    j["rejected_matches"] = r.rejected;
    if (r.merged) {
        j["evidence"] = r.evidence;
        j["joins"] = r.joins;
        j["base_template"] = {r.base_template.robot, r.base_template.seq};
        j["other_template"] = {r.other_template.robot, r.other_template.seq};
        j["base_experience"] = {r.base_experience.robot, r.base_experience.seq};
        j["other_experience"] = {r.other_experience.robot, r.other_experience.seq};
        j["x"] = r.base_x;
        j["y"] = r.base_y;
        j["base_t"] = r.base_t;
        j["other_t"] = r.other_t;
        j["g"] = {{"tx", r.transform.tx}, {"ty", r.transform.ty}, {"rot", r.transform.rot}};
        j["f"] = {r.transform.dx, r.transform.dy, r.transform.dth};
        nlohmann::ordered_json closures = nlohmann::ordered_json::array();
        for (const OfflineMergeReport::Closure& c : r.closures)
            closures.push_back({{"other_experience", {c.other_experience.robot, c.other_experience.seq}},
                                {"base_experience", {c.base_experience.robot, c.base_experience.seq}},
                                {"x", c.base_x},
                                {"y", c.base_y},
                                {"base_t", c.base_t},
                                {"other_t", c.other_t},
                                {"joins", c.joins},
                                {"g", {{"tx", c.transform.tx}, {"ty", c.transform.ty}, {"rot", c.transform.rot}}}});
        j["closures"] = closures;
        j["added"] = {{"templates", r.result.templates_added},
                      {"experiences", r.result.experiences_added},
                      {"links", r.result.links_added}};
        j["templates"] = r.templates;
        j["experiences"] = r.experiences;
        j["links"] = r.links;
        j["relax_passes"] = r.relax_passes;
        j["solve"] = {{"solved", r.solve.solved},
                      {"iterations", r.solve.iterations},
                      {"cost_before", r.solve.cost_before},
                      {"cost_after", r.solve.cost_after}};
    }
    return j.dump(2) + "\n";
}

bool write_outputs(const OfflineMergeOptions& o, const OfflineMergeReport& r, const SharedMap& map,
                   const Params& params, const std::string& map_bytes, std::string& error) {
    if (!o.out_map.empty() && !io::write_file_atomic(o.out_map, map_bytes, error)) return false;
    if (!o.json.empty() && !io::write_file_atomic(o.json, report_json(o, r), error)) return false;
    if (o.out_dir.empty()) return true;
    if (!io::make_directories(o.out_dir, error)) return false;
    nlohmann::ordered_json summary;
    summary["robot_id"] = r.base_robot;
    summary["templates"] = r.templates;
    summary["experiences"] = r.experiences;
    summary["links"] = r.links;
    // The configuration beside the map, as replay leaves it, so that the
    // merged map can be merged again (`ratslam merge AB/map.rsm C.map`).
    std::ostringstream config;
    io::save_config_toml(params, config);
    const std::pair<const char*, std::string> files[] = {
        {"config.toml", config.str()},
        {"experiences.csv", experiences_csv(map)}, {"links.csv", links_csv(map)},
        {"summary.json", summary.dump(2) + "\n"},  {"merge.json", report_json(o, r)},
        {"map.rsm", map_bytes},
    };
    for (const auto& [name, contents] : files)
        if (!io::write_file_atomic((fs::path(o.out_dir) / name).string(), contents, error)) return false;
    return true;
}

int run_merge(const OfflineMergeOptions& o) {
    std::string error, a_bytes, b_bytes;
    MapInfo a_info, b_info;
    if (!read_info(o.base_map, a_bytes, a_info, error) || !read_info(o.other_map, b_bytes, b_info, error)) {
        std::fprintf(stderr, "ratslam merge: %s\n", error.c_str());
        return 1;
    }
    if (a_info.robot == b_info.robot) {
        std::fprintf(stderr, "ratslam merge: %s and %s were both made by robot %u: nothing to merge\n",
                     o.base_map.c_str(), o.other_map.c_str(), a_info.robot);
        return 1;
    }
    const std::string config = o.config.empty() ? config_beside(o.base_map) : o.config;
    Params params;
    io::GeneralConfig general;
    if (!config.empty() && !io::load_config(config, params, general, error)) {
        std::fprintf(stderr, "ratslam merge: %s\n", error.c_str());
        return 1;
    }
    if (!apply_settings(o.settings, params, general)) return 1;
    int aw = 0, ah = 0, bw = 0, bh = 0;
    std::unique_ptr<Engine> a = load_map(o.base_map, a_bytes, a_info, params, b_info, aw, ah, error);
    std::unique_ptr<Engine> b = a ? load_map(o.other_map, b_bytes, b_info, params, MapInfo{}, bw, bh, error) : nullptr;
    if (!a || !b) {
        std::fprintf(stderr, "ratslam merge: %s%s\n", error.c_str(),
                     config.empty() ? "" : (" (configuration " + config + ")").c_str());
        return 1;
    }
    OfflineMergeReport r;
    if (!merge_offline(a->robot(), b->robot(), params, o.evidence, o.relax_loops, r, error)) {
        if (!error.empty()) {
            std::fprintf(stderr, "ratslam merge: %s\n", error.c_str());
            return 1;
        }
        std::fprintf(stderr,
                     "ratslam merge: no shared place: %u of B's experiences match A's templates, but no run of %d "
                     "consistent matches (%u rejected as inconsistent); nothing written\n",
                     r.candidates, o.evidence.min_matches, r.rejected);
        if (!o.json.empty() && !io::write_file_atomic(o.json, report_json(o, r), error))
            std::fprintf(stderr, "ratslam merge: %s\n", error.c_str());
        return kMergeNoSharedPlace;
    }
    const std::vector<std::uint8_t> bytes = encode_map(a->robot(), aw, ah);
    const std::string map_bytes(bytes.begin(), bytes.end());
    if (!write_outputs(o, r, a->map(), params, map_bytes, error)) {
        std::fprintf(stderr, "ratslam merge: %s\n", error.c_str());
        return 1;
    }
    if (!o.quiet)
        std::printf(
            "merged robot %u's map into robot %u's: B's experience %u:%u (t %.2f s) matches A's template %u:%u "
            "(experience %u:%u at %.2f, %.2f), %u consistent matches, %u rejected\n"
            "g = (%.3f m, %.3f m, %.1f deg), f = (%d, %d, %d) cells\n"
            "added %u templates, %u experiences, %u links: %u templates, %u experiences, %u links in %s "
            "(relaxed in %d passes%s)\n",
            r.other_robot, r.base_robot, r.other_experience.robot, r.other_experience.seq, r.other_t,
            r.base_template.robot, r.base_template.seq, r.base_experience.robot, r.base_experience.seq, r.base_x,
            r.base_y, r.evidence, r.rejected, r.transform.tx, r.transform.ty, r.transform.rot * 180.0 / kPi,
            r.transform.dx, r.transform.dy, r.transform.dth, r.result.templates_added, r.result.experiences_added,
            r.result.links_added, r.templates, r.experiences, r.links, (o.out_map.empty() ? o.out_dir : o.out_map).c_str(),
            r.relax_passes, r.solve.solved ? fmt(", solved in %d steps", r.solve.iterations).c_str() : "");
    if (!o.quiet)
        for (const OfflineMergeReport::Closure& c : r.closures)
            std::printf("closed a loop: B's experience %u:%u (t %.2f s) meets A's %u:%u again (at %.2f, %.2f), "
                        "g there (%.3f m, %.3f m, %.1f deg) against the merge's: %u joins\n",
                        c.other_experience.robot, c.other_experience.seq, c.other_t, c.base_experience.robot,
                        c.base_experience.seq, c.base_x, c.base_y, c.transform.tx, c.transform.ty,
                        c.transform.rot * 180.0 / kPi, c.joins);
    return 0;
}

}  // namespace

int merge_main(int argc, char** argv) {
    OfflineMergeOptions o;
    std::vector<std::string> maps;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        const bool has_value = i + 1 < argc;
        if (a == "-h" || a == "--help") {
            usage(stdout);
            return 0;
        } else if ((a == "-o" || a == "--config" || a == "--json" || a == "--out-dir") && has_value) {
            (a == "--config" ? o.config : a == "--json" ? o.json : a == "--out-dir" ? o.out_dir : o.out_map) = argv[++i];
        } else if (a == "--set" && has_value) {
            if (!add_setting("merge", argv[++i], o.settings)) return 2;
        } else if (a == "--merge-matches" && has_value) {
            if (!parse_int(argv[++i], 1, 1000, o.evidence.min_matches)) {
                std::fprintf(stderr, "ratslam merge: --merge-matches expects 1..1000, got '%s'\n", argv[i]);
                return 2;
            }
        } else if (a == "--compass-deg" && has_value) {
            if (!parse_compass_deg("merge", argv[++i], o.evidence)) return 2;
        } else if (a == "--relax" && has_value) {
            if (!parse_int(argv[++i], 0, 1000000, o.relax_loops)) {
                std::fprintf(stderr, "ratslam merge: --relax expects 0..1000000, got '%s'\n", argv[i]);
                return 2;
            }
        } else if (a == "--quiet") {
            o.quiet = true;
        } else if (!a.empty() && a[0] == '-') {
            std::fprintf(stderr, "ratslam merge: unknown option or missing value '%s'\n", a.c_str());
            usage(stderr);
            return 2;
        } else {
            maps.push_back(a);
        }
    }
    if (maps.size() != 2 || (o.out_map.empty() && o.out_dir.empty())) {
        usage(stderr);
        return 2;
    }
    o.base_map = maps[0];
    o.other_map = maps[1];
    return run_merge(o);
}

}  // namespace ratslam::tools
