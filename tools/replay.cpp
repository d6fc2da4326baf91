#include "replay.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <sstream>

#include "cli_args.hpp"
#include "format.hpp"
#include "ratslam/map_file.hpp"
#include "ratslam_io/config.hpp"
#include "ratslam_io/dataset.hpp"
#include "ratslam_io/frame_source.hpp"
#include "ratslam_io/files.hpp"
#include "shared_session.hpp"
#include <nlohmann/json.hpp>

namespace ratslam::tools {

namespace {

using Clock = std::chrono::steady_clock;

constexpr const char* kStageNames[] = {"visual_odometry", "local_view", "pose_cells", "experience_map"};

// Records how long each stage of every frame took, into arrays sized up front.
class StageTimer final : public StageObserver {
public:
    explicit StageTimer(std::size_t frames) {
        for (auto& v : samples_) v.reserve(frames);
        frame_.reserve(frames);
    }
    void begin_frame() { start_ = last_ = Clock::now(); }
    void stage_done(Stage stage) override {
        const Clock::time_point now = Clock::now();
        samples_[static_cast<std::size_t>(stage)].push_back(ms(now - last_));
        last_ = now;
    }
    void end_frame() { frame_.push_back(ms(Clock::now() - start_)); }

    std::vector<StageTiming> summary() {
        std::vector<StageTiming> out;
        for (std::size_t s = 0; s < samples_.size(); ++s)
            if (!samples_[s].empty()) out.push_back(summarise(kStageNames[s], samples_[s]));
        out.push_back(summarise("frame", frame_));
        return out;
    }

private:
    static double ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }
    static StageTiming summarise(const char* name, std::vector<double>& v) {
        StageTiming t;
        t.name = name;
        t.samples = v.size();
        if (v.empty()) return t;
        std::sort(v.begin(), v.end());
        t.median_ms = v[v.size() / 2];
        t.p95_ms = v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(v.size()))) - 1)];
        return t;
    }
    std::array<std::vector<double>, static_cast<std::size_t>(Stage::kCount)> samples_;
    std::vector<double> frame_;
    Clock::time_point start_, last_;
};

class ProgressBar {
public:
    ProgressBar(std::size_t total, bool enabled) : total_(total), enabled_(enabled && isatty(STDERR_FILENO) == 1) {}
    void update(std::size_t done) {
        if (!enabled_ || total_ == 0) return;
        const int percent = static_cast<int>(100 * done / total_);
        if (percent == last_) return;
        last_ = percent;
        const int width = 40, filled = percent * width / 100;
        std::fprintf(stderr, "\r[%.*s%*s] %3d%% %zu/%zu frames", filled, "########################################",
                     width - filled, "", percent, done, total_);
        if (done == total_) std::fputc('\n', stderr);
        std::fflush(stderr);
    }

private:
    std::size_t total_;
    bool enabled_;
    int last_ = -1;
};

std::string summary_text(const ReplaySummary& s) {
    std::string out;
    out += fmt("dataset            %s\n", s.dataset.c_str());
    out += fmt("frames             %zu\n", s.frames);
    out += fmt("templates          %u\n", s.templates);
    out += fmt("experiences        %u\n", s.experiences);
    out += fmt("links              %u\n", s.links);
    out += fmt("loop closures      %u\n", s.loop_closures);
    if (s.closures_gated > 0) out += fmt("closures gated     %u (refused: beyond odometry's drift)\n", s.closures_gated);
    if (s.switches_doubted > 0)
        out += fmt("switches doubted   %u (dropped: a view matched from short of its place)\n", s.switches_doubted);
    if (s.steps_keeping_travel > 0)
        out += fmt("travel kept        %u steps, %.2f m (past a view's first sight)\n", s.steps_keeping_travel,
                   s.travel_kept_m);
    if (s.odometry_gaps > 0)
        out += fmt("odometry gaps      %u (lost track at %u; at the others the view went on)\n", s.odometry_gaps,
                   s.tracks_lost);
    if (s.templates_refused + s.experiences_refused + s.links_refused > 0)
        out += fmt("refused (full)     templates %u, experiences %u, links %u\n", s.templates_refused,
                   s.experiences_refused, s.links_refused);
    if (s.shared && s.merged)
        out += fmt("merge              %sframe %llu (t %.2f s) onto robot %u's template %u:%u, %u matches, %u rejected\n",
                   s.merge.at_rest ? "at rest after the last " : "", static_cast<unsigned long long>(s.merge.frame),
                   s.merge.t, s.merge.peer_template.robot, s.merge.peer_template.robot, s.merge.peer_template.seq,
                   s.merge.evidence, s.merge_rejected);
    if (s.shared && s.merged && s.meetings.joins > 0)
        out += fmt("met again          %u joins to the peer's places after the merge (%u closing, in %u closures)\n",
                   s.meetings.joins, s.meetings.closing_joins, s.meetings.closures);
    else if (s.shared && !s.merged)
        out += fmt("merge              none: no consistent run of matches (%u rejected); the map is this robot's alone\n",
                   s.merge_rejected);
    if (s.solves_standing_still > 0)
        out += fmt("solved standing    %u times, the robot at rest between frames (exp_solve_at_rest)\n",
                   s.solves_standing_still);
    if (s.solve.solved)
        out += fmt("solved at rest     %d Gauss-Newton steps, cost %.1f -> %.1f (exp_solve_at_rest)\n",
                   s.solve.iterations, s.solve.cost_before, s.solve.cost_after);
    out += fmt("time per frame     %-16s %10s %10s\n", "stage", "median ms", "p95 ms");
    for (const StageTiming& t : s.stages)
        out += fmt("                   %-16s %10.4f %10.4f\n", t.name, t.median_ms, t.p95_ms);
    out += fmt("wall time          %.3f s (%.1f frames/s)\n", s.wall_s,
               s.wall_s > 0 ? static_cast<double>(s.frames) / s.wall_s : 0.0);
    return out;
}

std::string summary_json(const ReplaySummary& s) {
    nlohmann::ordered_json j;
    j["dataset"] = s.dataset;
    j["robot_id"] = s.robot_id;
    j["frames"] = s.frames;
    j["templates"] = s.templates;
    j["experiences"] = s.experiences;
    j["links"] = s.links;
    j["loop_closures"] = s.loop_closures;
    j["closures_gated"] = s.closures_gated;
    j["switches_doubted"] = s.switches_doubted;
    j["odometry_gaps"] = s.odometry_gaps;
    j["tracks_lost"] = s.tracks_lost;
    j["steps_keeping_travel"] = s.steps_keeping_travel;
    j["travel_kept_m"] = s.travel_kept_m;
    j["refused"] = {{"templates", s.templates_refused}, {"experiences", s.experiences_refused},
                    {"links", s.links_refused}};
    nlohmann::ordered_json stages = nlohmann::ordered_json::object();
    for (const StageTiming& t : s.stages) stages[t.name] = {{"median", t.median_ms}, {"p95", t.p95_ms}};
    j["time_per_frame_ms"] = stages;
    if (s.shared) {
        nlohmann::ordered_json m = {{"merged", s.merged}, {"rejected_matches", s.merge_rejected}};
        if (s.merged) {
            m["frame"] = s.merge.frame;
            m["t"] = s.merge.t;
            m["at_rest"] = s.merge.at_rest;
            m["peer_robot"] = s.merge.peer_template.robot;
            m["peer_template"] = {s.merge.peer_template.robot, s.merge.peer_template.seq};
            m["own_template"] = {s.merge.own_template.robot, s.merge.own_template.seq};
            m["evidence"] = s.merge.evidence;
            m["joins"] = s.merge.joins;
            m["closing_joins"] = s.merge.closing_joins;
            m["own_experience"] = {s.merge.own_experience.robot, s.merge.own_experience.seq};
            m["peer_experience"] = {s.merge.peer_experience.robot, s.merge.peer_experience.seq};
            m["x"] = s.merge.own_x;
            m["y"] = s.merge.own_y;
            m["g"] = {{"tx", s.merge.transform.tx}, {"ty", s.merge.transform.ty}, {"rot", s.merge.transform.rot}};
            m["f"] = {s.merge.transform.dx, s.merge.transform.dy, s.merge.transform.dth};
            m["meetings"] = meetings_json(s.meetings);
        }
        j["merge"] = m;
    }
    j["solve"] = {{"solved", s.solve.solved},
                  {"iterations", s.solve.iterations},
                  {"cost_before", s.solve.cost_before},
                  {"cost_after", s.solve.cost_after}};
    j["solves_standing_still"] = s.solves_standing_still;
    j["wall_s"] = s.wall_s;
    return j.dump(2) + "\n";
}

bool load_resume(const std::string& path, Robot& robot, int w, int h) {
    std::string bytes, error;
    if (!io::read_file(path, bytes, error)) {
        std::fprintf(stderr, "ratslam replay: %s\n", error.c_str());
        return false;
    }
    if (!decode_map(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), robot, w, h, error)) {
        std::fprintf(stderr, "ratslam replay: %s: %s\n", path.c_str(), error.c_str());
        return false;
    }
    return true;
}

void usage(std::FILE* f) {
    std::fputs(
        "usage: ratslam replay DATASET [--config FILE] [--set KEY=VALUE]... [--out DIR] [--resume MAP [--moved] | --shared MAP [--no-look-back]]\n"
        "                      [--merge-matches N] [--compass-deg D] [--robot-id N] [--odometry wheel|visual] [--no-progress] [--quiet]\n"
        "                      [--image-topic TOPIC] [--odom-topic TOPIC]\n"
        "  DATASET   a dataset directory (frames/, odometry.csv), a video file or a ROS 1 bag (.bag)\n"
        "  --config  TOML (.toml) or OpenRatSLAM INI config; default DATASET/config.ini if present\n"
        "  --set KEY=VALUE  a configuration key over the configuration (repeatable; any key of\n"
        "            docs/configuration.md, e.g. --set exp_settle_frames=0)\n"
        "  --out     write experiences.csv, links.csv, trajectory.tum, loop_closures.csv,\n"
        "            summary.txt, summary.json and map.rsm there\n"
        "  --resume  continue from a saved map file\n"
        "  --moved   with --resume: the robot may have moved since the map was saved; its first\n"
        "            frame is an odometry gap (it goes on from where the map left it only if the\n"
        "            view goes on; otherwise it relocalises or starts an island)\n"
        "  --shared  start from another robot's map (sequential sessions): map in this robot's\n"
        "            own frame until its views match that map's templates in a consistent run\n"
        "            (--merge-matches N distinct views, default 5), then merge and map on in it;\n"
        "            --compass-deg D: a match of views the robots' compasses (compass.csv) say\n"
        "            were seen facing more than D degrees apart is no evidence (default 45; 0: off).\n"
        "            Not merged by the last frame, the robot looks back at rest: its experiences,\n"
        "            in the order it made them, matched against that map's templates, as\n"
        "            ratslam merge does (--no-look-back: not)\n"
        "  --odometry visual  ignore the odometry columns and use visual odometry (a compass,\n"
        "            compass.csv, still gives each template its heading)\n"
        "  --image-topic, --odom-topic  a bag's topics; default from the config's topic_root as\n"
        "            OpenRatSLAM names them (<root>/camera/image[/compressed], <root>/odom); a bag\n"
        "            without the odometry topic is mapped with visual odometry\n",
        f);
}

// A sequential session's maps at its merge: this robot's own as it was
// (merge-own.rsm) and the shared one just after the merge (merge-shared.rsm).
// Without a merge, such files left by an earlier run in the directory go, so
// that none of them is taken for this run's.
bool write_merge_maps(const std::string& dir, const std::vector<std::uint8_t>& own,
                      const std::vector<std::uint8_t>& shared, std::string& error) {
    const std::pair<const char*, const std::vector<std::uint8_t>*> files[] = {{kMergeOwnMap, &own},
                                                                             {kMergeSharedMap, &shared}};
    for (const auto& [name, bytes] : files) {
        const std::string path = (std::filesystem::path(dir) / name).string();
        if (bytes->empty()) {
            std::error_code ec;
            std::filesystem::remove(path, ec);
            if (ec) {
                error = path + ": cannot remove the previous run's file: " + ec.message();
                return false;
            }
        } else if (!io::write_file_atomic(path, std::string(bytes->begin(), bytes->end()), error)) {
            return false;
        }
    }
    return true;
}

}  // namespace

nlohmann::ordered_json meetings_json(const MeetingCounters& meetings) {
    return {{"joins", meetings.joins},
            {"closing_joins", meetings.closing_joins},
            {"closures", meetings.closures},
            {"refused", meetings.refused}};
}

std::string experiences_csv(const SharedMap& map) {
    std::string out = "id,robot,seq,t,x,y,th,template_id\n";
    const ExperienceMap& em = map.experiences();
    for (std::uint32_t i = 0; i < em.size(); ++i) {
        const Experience& e = em.experience(i);
        out += fmt("%u,%u,%u,%.17g,%.17g,%.17g,%.17g,%u\n", i, e.id.robot, e.id.seq, e.t_created, e.x, e.y, e.th,
                   e.template_index);
    }
    return out;
}

std::string links_csv(const SharedMap& map) {
    std::string out = "from,to,d,heading,facing,dt\n";
    const ExperienceMap& em = map.experiences();
    for (std::uint32_t i = 0; i < em.link_count(); ++i) {
        const Link& l = em.link(i);
        out += fmt("%u,%u,%.17g,%.17g,%.17g,%.17g\n", l.from, l.to, l.d, l.heading, l.facing, l.dt);
    }
    return out;
}

std::string trajectory_tum(const SharedMap& map, const std::vector<double>& times,
                           const std::vector<RelativePose>& poses) {
    std::string out;
    for (std::size_t i = 0; i < poses.size(); ++i) {
        if (poses[i].experience == kNone) continue;
        const MapPose m = compose(map.experiences().experience(poses[i].experience), poses[i]);
        out += fmt("%.9f %.9g %.9g 0 0 0 %.9g %.9g\n", times[i], m.x, m.y, std::sin(m.th / 2), std::cos(m.th / 2));
    }
    return out;
}

std::string closures_csv(const SharedMap& map, const std::vector<ClosureRecord>& closures) {
    std::string out = "t,frame,from,to,to_t\n";
    for (const ClosureRecord& c : closures)
        out += fmt("%.9f,%zu,%u,%u,%.9f\n", c.t, c.frame, c.from, c.to, map.experiences().experience(c.to).t_created);
    return out;
}

bool add_setting(const char* tool, const char* setting, std::vector<std::string>& settings) {
    io::Config scratch;
    std::string error;
    if (!io::apply_config_setting(setting, scratch, error)) {
        std::fprintf(stderr, "ratslam %s: %s\n", tool, error.c_str());
        return false;
    }
    settings.emplace_back(setting);
    return true;
}

bool apply_settings(const std::vector<std::string>& settings, Params& params, io::GeneralConfig& general) {
    io::Config c{params, general};
    for (const std::string& s : settings) {
        std::string error;
        if (!io::apply_config_setting(s, c, error)) {
            std::fprintf(stderr, "ratslam: %s\n", error.c_str());
            return false;
        }
    }
    params = c.params;
    general = c.general;
    return true;
}

bool resolve_config(const std::string& explicit_path, const std::string& dataset,
                    const std::vector<std::string>& settings, Params& params, io::GeneralConfig& general,
                    std::string& used_path) {
    used_path = explicit_path;
    if (used_path.empty()) {
        std::error_code ec;
        const std::filesystem::path candidate =
            std::filesystem::is_directory(dataset, ec) ? std::filesystem::path(dataset) / "config.ini"
                                                        : std::filesystem::path(dataset).parent_path() / "config.ini";
        if (std::filesystem::is_regular_file(candidate, ec)) used_path = candidate.string();
    }
    params = Params{};
    general = io::GeneralConfig{};
    std::string error;
    if (!used_path.empty() && !io::load_config(used_path, params, general, error)) {
        std::fprintf(stderr, "ratslam: %s\n", error.c_str());
        return false;
    }
    return apply_settings(settings, params, general);
}

int run_replay(const ReplayOptions& o, ReplaySummary* summary_out) {
    Params params;
    io::GeneralConfig general;
    std::string config_path;
    if (!resolve_config(o.config, o.dataset, o.settings, params, general, config_path)) return 1;

    std::string error;
    const std::unique_ptr<io::FrameSource> source =
        io::open_frame_source(o.dataset, io::BagTopics{o.image_topic, o.odom_topic, general.topic_root}, error);
    if (!source) {
        std::fprintf(stderr, "ratslam replay: %s\n", error.c_str());
        return 1;
    }
    io::FrameSource& reader = *source;
    // A recording without odometry (a bag with no odometry topic) can only be
    // mapped with visual odometry.
    const bool visual_odometry = o.visual_odometry || !reader.has_odometry();
    if (!o.quiet && !reader.description().empty())
        std::fprintf(stderr, "ratslam replay: %s\n", reader.description().c_str());
    if (const ParamError pe = validate(params, reader.width(), reader.height())) {
        std::fprintf(stderr, "ratslam replay: %s: key '%s' %s (images are %dx%d)\n",
                     config_label(config_path).c_str(), pe.key, pe.message,
                     reader.width(), reader.height());
        return 1;
    }
    if (!o.quiet && !config_path.empty()) std::fprintf(stderr, "ratslam replay: configuration %s\n", config_path.c_str());

    auto engine = std::make_unique<Engine>(params, o.robot_id, reader.width(), reader.height());
    if (!o.resume_map.empty() && !load_resume(o.resume_map, engine->robot(), reader.width(), reader.height())) return 1;
    SharedSession session;
    if (!o.shared_map.empty() &&
        !session.open(o.shared_map, params, o.robot_id, reader.width(), reader.height(), o.merge, error)) {
        std::fprintf(stderr, "ratslam replay: %s\n", error.c_str());
        return 1;
    }
    // The robot mapping, and the map it works on: its own, or the shared one
    // after a merge.
    Robot* robot = &engine->robot();

    const std::size_t n = reader.size();
    std::vector<double> times;
    std::vector<RelativePose> poses;
    std::vector<ClosureRecord> closures;
    times.reserve(n);
    poses.reserve(n);
    StageTimer timer(n);
    ProgressBar progress(n, o.progress);
    io::Frame frame;
    std::uint32_t odometry_gaps = 0, tracks_lost = 0, solves_standing_still = 0, steps_keeping_travel = 0;
    double travel_kept_m = 0.0;
    // A sequential session's two maps at the frame it merged, for the figures of
    // a merge step by step (the thesis's figures 20 to 27 (b) and (c)).
    std::vector<std::uint8_t> own_at_merge, shared_at_merge;
    // A merge (live, or at rest after the last frame): everything recorded so
    // far refers to the own map, so it moves into the shared one.
    auto moved_into_shared = [&]() {
        const std::vector<std::uint32_t>& to = session.remap().experience_map;
        for (RelativePose& p : poses)
            if (p.experience != kNone) p.experience = to[p.experience];
        for (ClosureRecord& c : closures) c.from = to[c.from], c.to = to[c.to];
        own_at_merge = encode_map(*robot, reader.width(), reader.height());
        robot = &session.merged_robot();
        shared_at_merge = encode_map(*robot, reader.width(), reader.height());
        const MergeEvent& e = session.event();
        if (o.quiet) return;
        std::fprintf(stderr,
                     "ratslam replay: merged into robot %u's map %s frame %llu (t %.2f s, at %.2f,%.2f in its frame): "
                     "view matches its template %u:%u, %u consistent matches, %u rejected; "
                     "g = (%.3f m, %.3f m, %.1f deg), f = (%d, %d, %d) cells\n",
                     session.peer_robot(), e.at_rest ? "at rest after its last" : "at",
                     static_cast<unsigned long long>(e.frame), e.t, e.own_x, e.own_y, e.peer_template.robot,
                     e.peer_template.seq, e.evidence, e.inconsistent, e.transform.tx, e.transform.ty,
                     e.transform.rot * 180.0 / 3.14159265358979323846, e.transform.dx, e.transform.dy,
                     e.transform.dth);
    };
    const Clock::time_point t0 = Clock::now();
    while (reader.next(frame, error)) {
        const ImageView view{frame.pixels.data(), frame.width, frame.height, frame.width};
        // With visual odometry the camera measures the speeds; a compass
        // (compass.csv) still gives the templates their headings.
        Odometry odometry{frame.vtrans, frame.vrot, frame.compass};
        odometry.visual = visual_odometry;
        if (frame.odometry_gap || (o.moved && frame.index == 0)) {
            robot->mark_odometry_gap();
            ++odometry_gaps;
        }
        timer.begin_frame();
        const FrameResult r = robot->process(view, frame.t, &odometry, &timer);
        timer.end_frame();
        times.push_back(frame.t);
        poses.push_back(robot->relative_pose());
        if (r.loop_closure) closures.push_back(ClosureRecord{frame.t, frame.index, r.closure_from, r.closure_to});
        if (r.lost_track) ++tracks_lost;
        if (r.travel_kept > 0.0) {
            ++steps_keeping_travel;
            travel_kept_m += r.travel_kept;
        }
        // Between frames, as the daemon does: a robot standing still has its map solved.
        if (robot->solve_if_at_rest().solved) ++solves_standing_still;
        if (session.merged()) session.after_merged_frame(r);
        if (!o.shared_map.empty() && !session.merged()) {
            if (session.after_frame(*robot, r, frame.t, error)) {
                moved_into_shared();
            } else if (!error.empty()) {
                std::fprintf(stderr, "ratslam replay: merge failed: %s\n", error.c_str());
                return 1;
            }
        }
        progress.update(frame.index + 1);
    }
    if (!error.empty()) {
        std::fprintf(stderr, "ratslam replay: %s\n", error.c_str());
        return 1;
    }
    // At rest, as a fleet member looks back: the maps searched for the place
    // the live views never merged on.
    if (!o.shared_map.empty() && !session.merged() && o.look_back) {
        if (session.look_back(*robot, times.empty() ? 0.0 : times.back(), error)) {
            moved_into_shared();
        } else if (!error.empty()) {
            std::fprintf(stderr, "ratslam replay: merge failed: %s\n", error.c_str());
            return 1;
        }
    }
    session.finish();
    // The recording is over and the robot at rest, where the daemon solves its
    // map (at the end of its recording, or FleetMember::idle): so does the
    // replay (nothing if it was solved standing still and is unchanged since).
    const PoseGraphResult solve = solve_at_rest(robot->map().experiences(), params.em);
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();

    const SharedMap& map = robot->map();
    const RobotCounters& c = robot->counters();
    ReplaySummary s;
    s.dataset = o.dataset;
    s.robot_id = o.robot_id;
    s.frames = times.size();
    s.templates = map.templates().size();
    s.experiences = map.experiences().size();
    s.links = map.experiences().link_count();
    s.loop_closures = static_cast<std::uint32_t>(closures.size());
    s.templates_refused = c.templates_refused;
    s.experiences_refused = c.experiences_refused;
    s.links_refused = c.links_refused;
    s.closures_gated = c.closures_gated;
    s.switches_doubted = c.switches_doubted;
    s.odometry_gaps = odometry_gaps;
    s.tracks_lost = tracks_lost;
    s.steps_keeping_travel = steps_keeping_travel;
    s.travel_kept_m = travel_kept_m;
    s.stages = timer.summary();
    s.wall_s = wall;
    s.shared = !o.shared_map.empty();
    s.merged = session.merged();
    if (s.merged) s.merge = session.event();
    s.merge_rejected = session.rejected();
    s.meetings = session.meetings();
    s.solve = solve;
    s.solves_standing_still = solves_standing_still;

    if (!o.out_dir.empty()) {
        if (!io::make_directories(o.out_dir, error)) {
            std::fprintf(stderr, "ratslam replay: %s\n", error.c_str());
            return 1;
        }
        const std::vector<std::uint8_t> map_bytes = encode_map(*robot, reader.width(), reader.height());
        std::ostringstream effective;
        io::save_config_toml(params, effective);
        const std::pair<const char*, std::string> files[] = {
            {"experiences.csv", experiences_csv(map)},
            {"links.csv", links_csv(map)},
            {"trajectory.tum", trajectory_tum(map, times, poses)},
            {"loop_closures.csv", closures_csv(map, closures)},
            {"summary.txt", summary_text(s)},
            {"summary.json", summary_json(s)},
            {"config.toml", effective.str()},
            {"map.rsm", std::string(map_bytes.begin(), map_bytes.end())},
        };
        for (const auto& [name, contents] : files) {
            if (!io::write_file_atomic((std::filesystem::path(o.out_dir) / name).string(), contents, error)) {
                std::fprintf(stderr, "ratslam replay: %s\n", error.c_str());
                return 1;
            }
        }
        if (!write_merge_maps(o.out_dir, own_at_merge, shared_at_merge, error)) {
            std::fprintf(stderr, "ratslam replay: %s\n", error.c_str());
            return 1;
        }
    }
    if (!o.quiet) std::fputs(summary_text(s).c_str(), stdout);
    if (summary_out != nullptr) *summary_out = s;
    return 0;
}

int replay_main(int argc, char** argv) {
    ReplayOptions o;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&](const char* name) -> const char* {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "ratslam replay: %s needs a value\n", name);
                return nullptr;
            }
            return argv[++i];
        };
        // Options that take a path: where each one goes.
        const std::pair<const char*, std::string*> path_options[] = {
            {"--config", &o.config},           {"--out", &o.out_dir},
            {"--resume", &o.resume_map},       {"--shared", &o.shared_map},
            {"--image-topic", &o.image_topic}, {"--odom-topic", &o.odom_topic}};
        std::string* path_target = nullptr;
        for (const auto& [name, target] : path_options)
            if (a == name) path_target = target;
        if (a == "-h" || a == "--help") {
            usage(stdout);
            return 0;
        } else if (path_target != nullptr) {
            const char* v = value(a.c_str());
            if (v == nullptr) return 2;
            *path_target = v;
        } else if (a == "--set") {
            const char* v = value("--set");
            if (v == nullptr || !add_setting("replay", v, o.settings)) return 2;
        } else if (a == "--compass-deg") {
            const char* v = value("--compass-deg");
            if (v == nullptr || !parse_compass_deg("replay", v, o.merge)) return 2;
        } else if (a == "--merge-matches") {
            const char* v = value("--merge-matches");
            if (v == nullptr) return 2;
            if (!parse_int(v, 1, 1000, o.merge.min_matches)) {
                std::fprintf(stderr, "ratslam replay: --merge-matches expects 1..1000, got '%s'\n", v);
                return 2;
            }
        } else if (a == "--robot-id") {
            const char* v = value("--robot-id");
            if (v == nullptr) return 2;
            int id = 0;
            if (!parse_int(v, 0, 65535, id)) {
                std::fprintf(stderr, "ratslam replay: --robot-id expects 0..65535, got '%s'\n", v);
                return 2;
            }
            o.robot_id = static_cast<std::uint16_t>(id);
        } else if (a == "--odometry") {
            const char* v = value("--odometry");
            if (v == nullptr || !parse_odometry("replay", v, o.visual_odometry)) return 2;
        } else if (a == "--moved") {
            o.moved = true;
        } else if (a == "--no-look-back") {
            o.look_back = false;
        } else if (a == "--no-progress") {
            o.progress = false;
        } else if (a == "--quiet") {
            o.quiet = true;
        } else if (!take_dataset_argument("replay", a, o.dataset, usage)) {
            return 2;
        }
    }
    if (o.dataset.empty()) {
        usage(stderr);
        return 2;
    }
    if (!o.shared_map.empty() && !o.resume_map.empty()) {
        std::fprintf(stderr, "ratslam replay: --shared and --resume cannot be combined\n");
        return 2;
    }
    if (o.moved && o.resume_map.empty()) {
        std::fprintf(stderr, "ratslam replay: --moved goes with --resume\n");
        return 2;
    }
    if (!o.look_back && o.shared_map.empty()) {
        std::fprintf(stderr, "ratslam replay: --no-look-back goes with --shared\n");
        return 2;
    }
    return run_replay(o);
}

}  // namespace ratslam::tools
