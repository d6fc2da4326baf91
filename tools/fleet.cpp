#include "fleet.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <memory>
#include <sstream>

#include "cli_args.hpp"
#include "ratslam/map_file.hpp"
#include "ratslam_io/config.hpp"
#include "ratslam_io/files.hpp"
#include "ratslam_io/frame_source.hpp"
#include "replay.hpp"
#include <nlohmann/json.hpp>

namespace ratslam::tools {

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
// A robot at rest relaxes on this tick, as the daemon's fleet timer does.
constexpr double kIdleTickS = 0.05;

// A robot's map as it was just before and just after one of its merges, for
// the figures of the merge step by step: written as merge-PEER-own.rsm and
// merge-PEER-shared.rsm beside its map.
struct MergeMaps {
    std::uint16_t peer = 0;
    std::vector<std::uint8_t> own, shared;
};

// Keeps each merge's two maps (a merge is rare: two map encodings each).
class MergeMapKeeper final : public MergeObserver {
public:
    MergeMapKeeper(int width, int height) : width_(width), height_(height) {}
    void before_merge(const FleetMember& member) override {
        before_ = encode_map(member.robot(), width_, height_);
    }
    void after_merge(const FleetMember& member, const FleetMerge& merge) override {
        maps_.push_back(MergeMaps{merge.peer, std::move(before_), encode_map(member.robot(), width_, height_)});
        before_.clear();
    }
    const std::vector<MergeMaps>& maps() const { return maps_; }

private:
    int width_, height_;
    std::vector<std::uint8_t> before_;
    std::vector<MergeMaps> maps_;
};

// One robot of the run: its recording, its engine, what it has been through.
struct Player {
    std::string name;
    Params params;            // its own configuration (its dataset's, or --config), with --set
    std::string config_path;  // where it came from; empty: the defaults
    std::unique_ptr<io::FrameSource> source;
    std::unique_ptr<FleetMember> member;
    std::unique_ptr<MergeMapKeeper> merge_maps;
    io::Frame frame;     // the next frame, when `has_frame`
    bool has_frame = false;
    std::vector<double> times;
    std::vector<RelativePose> poses;
    std::vector<ClosureRecord> closures;
    std::size_t merges_reported = 0;
    std::uint32_t odometry_gaps = 0, tracks_lost = 0;
    bool visual_odometry = false;  // --odometry visual, or a recording without odometry
};

// A published delta on its way: it owns its template's pixels, since the
// sender's map may change before the delta is delivered.
struct Message {
    Delta delta;
    std::vector<std::uint8_t> pixels;
    std::size_t from = 0;
    double deliver_at = 0.0;
};

std::size_t delta_size(const Delta& d) {
    // What the exchange carries before compression: ids and fields, and a
    // template's pixels. An estimate for the summary, not the wire format.
    switch (d.kind) {
        case DeltaKind::Template: return 6 + 16 + d.templ.cells;
        case DeltaKind::Experience: return 6 + 6 + 24 + 12 + 8;
        case DeltaKind::Link: return 6 + 12 + 32;
        case DeltaKind::Merge: return 6 + 2 + 40 + 24;
    }
    return 0;
}

std::string name_of(const std::string& dataset) {
    std::filesystem::path p(dataset);
    if (p.filename().empty()) p = p.parent_path();
    return p.filename().string();
}

bool advance(Player& p, std::string& error) {
    p.has_frame = p.source->next(p.frame, error);
    return p.has_frame || error.empty();
}

void deliver(Message& m, std::vector<Player>& players) {
    if (m.delta.kind == DeltaKind::Template) m.delta.templ.pixels = m.pixels.data();
    for (std::size_t r = 0; r < players.size(); ++r)
        if (r != m.from) players[r].member->receive(m.delta);
}

// Queues what `p` published since it last did.
void send(Player& p, std::size_t from, double deliver_at, std::deque<Message>& in_flight,
          std::vector<Delta>& published, FleetSummary& s) {
    published.clear();
    p.member->publish(published);
    for (const Delta& d : published) {
        Message m;
        m.delta = d;
        if (d.kind == DeltaKind::Template) m.pixels.assign(d.templ.pixels, d.templ.pixels + d.templ.cells);
        m.from = from;
        m.deliver_at = deliver_at;
        in_flight.push_back(std::move(m));
        ++s.deltas;
        s.delta_bytes += delta_size(d);
    }
}

// Everything in flight arrives, and what that makes the robots publish
// (joins of a merge, a merge on a delivered event) in turn.
void deliver_all(std::deque<Message>& in_flight, std::vector<Player>& players, std::vector<Delta>& published,
                 FleetSummary& s) {
    while (!in_flight.empty()) {
        Message m = std::move(in_flight.front());
        in_flight.pop_front();
        deliver(m, players);
        for (std::size_t from = 0; from < players.size(); ++from)
            send(players[from], from, m.deliver_at, in_flight, published, s);
    }
}

bool all_settled(const std::vector<Player>& players) {
    for (const Player& p : players)
        if (!p.member->settled()) return false;
    return true;
}

void report_merges(Player& p, bool quiet) {
    const std::vector<FleetMerge>& merges = p.member->merges();
    for (; p.merges_reported < merges.size(); ++p.merges_reported) {
        const FleetMerge& m = merges[p.merges_reported];
        if (quiet) continue;
        std::fprintf(stderr,
                     "ratslam fleet: robot %u (%s) merged robot %u at its frame %llu (t %.2f s, at %.2f,%.2f): %s; "
                     "%u joins (%u closing); overlap %u places agree, %u disagree; g = (%.3f m, %.3f m, %.1f deg)\n",
                     p.member->id(), p.name.c_str(), m.peer, static_cast<unsigned long long>(m.frame), m.t, m.x, m.y,
                     m.via == p.member->id()
                         ? ("own evidence, " + std::to_string(m.evidence) + (m.at_rest ? " matches at rest" : " matches"))
                               .c_str()
                         : ("robot " + std::to_string(m.via) + "'s merge event").c_str(),
                     m.joins, m.closing_joins, m.overlap_agreeing, m.overlap_disagreeing, m.transform.tx, m.transform.ty,
                     m.transform.rot * kRadToDeg);
    }
}

nlohmann::ordered_json robot_json(const FleetRobotSummary& r) {
        nlohmann::ordered_json jr;
        jr["name"] = r.name;
        jr["robot_id"] = r.id;
        jr["frames"] = r.frames;
        jr["templates"] = r.templates;
        jr["experiences"] = r.experiences;
        jr["links"] = r.links;
        jr["loop_closures"] = r.loop_closures;
        jr["odometry"] = r.visual_odometry ? "visual" : "wheel";
        jr["odometry_gaps"] = r.odometry_gaps;
        jr["tracks_lost"] = r.tracks_lost;
        jr["rejected_matches"] = r.rejected_matches;
        jr["closures_gated"] = r.closures_gated;
        jr["switches_doubted"] = r.switches_doubted;
        char digest[20];
        std::snprintf(digest, sizeof digest, "%016llx", static_cast<unsigned long long>(r.digest));
        jr["digest"] = digest;
        jr["meetings"] = meetings_json(r.meetings);
        jr["solves_at_rest"] = r.counters.solves_at_rest;
        jr["deltas"] = {{"applied", r.counters.applied},       {"duplicates", r.counters.duplicates},
                        {"pending", r.counters.pending},       {"pending_dropped", r.counters.pending_dropped},
                        {"full", r.counters.full},             {"invalid", r.counters.invalid},
                        {"merges_cancelled", r.counters.merges_cancelled()},
                        {"cancelled_disagreeing", r.counters.cancelled_disagreeing},
                        {"cancelled_rival", r.counters.cancelled_rival},
                        {"cancelled_unseen", r.counters.cancelled_unseen},
                        {"cancelled_ambiguous", r.counters.cancelled_ambiguous},
                        {"peers_refused", r.counters.peers_refused},
                        {"compass_disagreeing", r.counters.compass_disagreeing},
                        {"evidence_deferred", r.counters.evidence_deferred}};
        nlohmann::ordered_json merges = nlohmann::ordered_json::array();
        for (const FleetMerge& m : r.merges)
            merges.push_back({{"peer", m.peer},
                              {"via", m.via},
                              {"frame", m.frame},
                              {"t", m.t},
                              {"x", m.x},
                              {"y", m.y},
                              {"own_experience", {m.own_experience.robot, m.own_experience.seq, m.own_experience_t}},
                              {"peer_experience", {m.peer_experience.robot, m.peer_experience.seq, m.peer_experience_t}},
                              {"evidence", m.evidence},
                              {"at_rest", m.at_rest},
                              {"joins", m.joins},
                              {"closing_joins", m.closing_joins},
                              {"overlap", {{"agreeing", m.overlap_agreeing}, {"disagreeing", m.overlap_disagreeing}}},
                              {"g", {{"tx", m.transform.tx}, {"ty", m.transform.ty}, {"rot", m.transform.rot}}},
                              {"f", {m.transform.dx, m.transform.dy, m.transform.dth}},
                              {"maps", {fleet_merge_map_name(m.peer, false), fleet_merge_map_name(m.peer, true)}}});
        jr["merges"] = merges;
        return jr;
}

nlohmann::ordered_json summary_json(const FleetSummary& s, double latency) {
    nlohmann::ordered_json j;
    j["robots"] = nlohmann::ordered_json::array();
    for (const FleetRobotSummary& r : s.robots) j["robots"].push_back(robot_json(r));
    j["latency_s"] = latency;
    j["deltas"] = s.deltas;
    j["delta_bytes"] = s.delta_bytes;
    j["converged"] = s.converged;
    j["settled"] = s.settled;
    j["settle_ticks"] = s.settle_ticks;
    j["wall_s"] = s.wall_s;
    return j;
}

// Each merge's two maps; and no such file of an earlier run that this one did
// not make (a figure must not show a merge that did not happen).
bool write_merge_maps(const std::filesystem::path& dir, const std::vector<MergeMaps>& maps, std::string& error) {
    std::vector<std::string> written;
    for (const MergeMaps& m : maps) {
        for (const bool shared : {false, true}) {
            const std::vector<std::uint8_t>& bytes = shared ? m.shared : m.own;
            written.push_back(fleet_merge_map_name(m.peer, shared));
            if (!io::write_file_atomic((dir / written.back()).string(), std::string(bytes.begin(), bytes.end()), error))
                return false;
        }
    }
    std::error_code ec;
    std::vector<std::filesystem::path> stale;
    for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        const bool merge_map = name.rfind("merge-", 0) == 0 && name.ends_with(".rsm");
        if (merge_map && std::find(written.begin(), written.end(), name) == written.end()) stale.push_back(it->path());
    }
    for (const auto& path : stale) {
        if (!std::filesystem::remove(path, ec) && ec) {
            error = path.string() + ": cannot remove the previous run's file: " + ec.message();
            return false;
        }
    }
    return true;
}

bool write_outputs(const FleetOptions& o, const std::vector<Player>& players, const FleetSummary& s, int width,
                   int height) {
    std::string error;
    for (std::size_t i = 0; i < players.size(); ++i) {
        const Player& p = players[i];
        std::ostringstream effective;
        io::save_config_toml(p.params, effective);
        const std::filesystem::path dir = std::filesystem::path(o.out_dir) / p.name;
        if (!io::make_directories(dir.string(), error)) {
            std::fprintf(stderr, "ratslam fleet: %s\n", error.c_str());
            return false;
        }
        const SharedMap& map = p.member->map();
        // With its fleet state, so that a robot's map can seed its daemon.
        const FleetState fleet = p.member->saved_state();
        const std::vector<std::uint8_t> bytes = encode_map(p.member->robot(), width, height, &fleet);
        const std::pair<const char*, std::string> files[] = {
            {"experiences.csv", experiences_csv(map)},
            {"links.csv", links_csv(map)},
            {"trajectory.tum", trajectory_tum(map, p.times, p.poses)},
            {"loop_closures.csv", closures_csv(map, p.closures)},
            {"summary.json", robot_json(s.robots[i]).dump(2) + "\n"},
            {"config.toml", effective.str()},
            {"map.rsm", std::string(bytes.begin(), bytes.end())},
        };
        for (const auto& [name, contents] : files)
            if (!io::write_file_atomic((dir / name).string(), contents, error)) {
                std::fprintf(stderr, "ratslam fleet: %s\n", error.c_str());
                return false;
            }
        if (!write_merge_maps(dir, p.merge_maps->maps(), error)) {
            std::fprintf(stderr, "ratslam fleet: %s\n", error.c_str());
            return false;
        }
    }
    const std::string json = summary_json(s, o.latency_s).dump(2) + "\n";
    if (!io::write_file_atomic((std::filesystem::path(o.out_dir) / "fleet.json").string(), json, error)) {
        std::fprintf(stderr, "ratslam fleet: %s\n", error.c_str());
        return false;
    }
    return true;
}

void print_summary(const FleetSummary& s) {
    std::printf("%-10s %3s %7s %9s %11s %6s %8s  %-16s %s\n", "robot", "id", "frames", "templates", "experiences",
                "links", "closures", "digest", "merged");
    for (const FleetRobotSummary& r : s.robots) {
        std::string merged;
        for (const FleetMerge& m : r.merges)
            merged += (merged.empty() ? "" : ", ") + std::to_string(m.peer) + "@" + std::to_string(m.frame) +
                      (m.via == r.id ? "" : " via " + std::to_string(m.via));
        std::printf("%-10s %3u %7zu %9u %11u %6u %8u  %016llx %s\n", r.name.c_str(), r.id, r.frames, r.templates,
                    r.experiences, r.links, r.loop_closures, static_cast<unsigned long long>(r.digest),
                    merged.empty() ? "-" : merged.c_str());
    }
    std::printf("deltas             %llu (%.1f kB before compression)\n", static_cast<unsigned long long>(s.deltas),
                static_cast<double>(s.delta_bytes) / 1000.0);
    std::printf("shared structure   %s\n", s.converged ? "identical on every robot (same digest)"
                                                       : "not the same on every robot (see the digests)");
    std::printf("maps               %s after %d ticks at rest\n", s.settled ? "settled" : "still relaxing",
                s.settle_ticks);
    std::printf("wall time          %.3f s\n", s.wall_s);
}

void usage(std::FILE* f) {
    std::fputs(
        "usage: ratslam fleet DATASET DATASET... [--config FILE] [--set KEY=VALUE]... [--out DIR] [--merge-matches N]\n"
        "                     [--latency S] [--odometry wheel|visual] [--quiet]\n"
        "  Plays the robots' recordings at the same time (interleaved by timestamp), robot i\n"
        "  (id i, from 0) playing the i-th DATASET with its own engine. They share only the\n"
        "  deltas they publish (templates, experiences, links, merge events); each merges a\n"
        "  peer into its own frame on a run of consistent matches, or on a peer's merge event.\n"
        "  --config  TOML or OpenRatSLAM INI for every robot; default each DATASET's own\n"
        "            config.ini (else the defaults). The robots' template and pose-cell\n",
        f);
    // The keys of structure_keys, wrapped at the usage text's width.
    std::string line = "            geometry must agree:";
    for (const StructureKey& k : structure_keys(Params{})) {
        if (line.size() + 1 + std::strlen(k.name) > 88) {
            std::fprintf(f, "%s\n", line.c_str());
            line = "           ";
        }
        line += std::string(" ") + k.name;
    }
    std::fprintf(f, "%s\n", line.c_str());
    std::fputs(
        "  --set KEY=VALUE  a configuration key over every robot's configuration (repeatable;\n"
        "            any key of docs/configuration.md, e.g. --set exp_settle_frames=0)\n"
        "  --out     per robot DIR/NAME/{map.rsm,experiences.csv,links.csv,trajectory.tum,config.toml}\n"
        "            and DIR/fleet.json (merges, digests, counters)\n"
        "  --merge-matches N  distinct consistent matches needed to merge (default 5)\n"
        "  --confirm-m M      metres a run of evidence must stand before the merge (default 5)\n"
        "  --confirm-compass-m M  the same for a run every match of which both robots'\n"
        "                     compasses checked (compass.csv; default 2)\n"
        "  --compass-deg D    a match of views the robots' compasses say were seen facing\n"
        "                     more than D degrees apart is no evidence (default 45; 0: off)\n"
        "  --confirm-gap-m M  metres (and 10 frames) without a match that agrees with the run\n"
        "                     that end it (default 1)\n"
        "  --latency S        seconds a delta takes to reach the peers (default 0)\n"
        "  --odometry visual  every robot maps with visual odometry, the odometry columns\n"
        "                     ignored (a compass, compass.csv, still gives each template its\n"
        "                     heading); a recording without odometry always does\n"
        "  --look-back N      at rest, N of an unmerged peer's experiences matched against\n"
        "                     the robot's templates per tick, to merge on (default 4; 0: off)\n"
        "  --evidence-per-frame N  at most N unmerged peers' templates matched by a frame's\n"
        "                     view, the peers taking turns (default 20000; 0: no limit)\n"
        "  --settle-frames N  at most N ticks of relaxation at rest once all recordings are\n"
        "                     over, until every map is settled (default 2000); a robot\n"
        "                     whose recording ended earlier relaxes every 50 ms meanwhile\n",
        f);
}

}  // namespace

std::string fleet_merge_map_name(std::uint16_t peer, bool shared) {
    return "merge-" + std::to_string(peer) + (shared ? "-shared.rsm" : "-own.rsm");
}

int run_fleet(const FleetOptions& o, FleetSummary* summary_out) {
    if (o.datasets.size() < 2) {
        std::fprintf(stderr, "ratslam fleet: give at least two datasets\n");
        return 2;
    }
    std::string error;
    std::vector<Player> players(o.datasets.size());
    for (std::size_t i = 0; i < o.datasets.size(); ++i) {
        Player& p = players[i];
        p.name = name_of(o.datasets[i]);
        for (std::size_t k = 0; k < i; ++k)
            if (players[k].name == p.name) p.name += "_" + std::to_string(i);
        io::GeneralConfig general;
        if (!resolve_config(o.config, o.datasets[i], o.settings, p.params, general, p.config_path)) return 1;
        p.source = io::open_frame_source(o.datasets[i], io::BagTopics{"", "", general.topic_root}, error);
        if (!p.source) {
            std::fprintf(stderr, "ratslam fleet: %s\n", error.c_str());
            return 1;
        }
        // A recording without odometry (a bag with no odometry topic, a
        // video alone) can only be mapped with visual odometry, as a daemon
        // with a camera and no encoders maps.
        p.visual_odometry = o.visual_odometry || !p.source->has_odometry();
        if (p.visual_odometry && !o.visual_odometry && !o.quiet)
            std::fprintf(stderr, "ratslam fleet: %s: no odometry: mapped with visual odometry\n", p.name.c_str());
        if (p.source->width() != players[0].source->width() || p.source->height() != players[0].source->height()) {
            std::fprintf(stderr, "ratslam fleet: %s: images are %dx%d, the first dataset's %dx%d\n",
                         o.datasets[i].c_str(), p.source->width(), p.source->height(), players[0].source->width(),
                         players[0].source->height());
            return 1;
        }
        if (const ParamError pe = validate(p.params, p.source->width(), p.source->height())) {
            std::fprintf(stderr, "ratslam fleet: %s: key '%s' %s (images are %dx%d)\n",
                         config_label(p.config_path).c_str(), pe.key, pe.message, p.source->width(), p.source->height());
            return 1;
        }
        if (const StructureDifference d = structure_difference(p.params, players[0].params); d.name != nullptr) {
            std::fprintf(stderr,
                         "ratslam fleet: %s: key '%s' differs from %s's (%g against %g): the robots share templates "
                         "and pose-cell places, which needs the same\n",
                         config_label(p.config_path).c_str(), d.name, config_label(players[0].config_path).c_str(), d.a,
                         d.b);
            return 1;
        }
    }
    const int width = players[0].source->width(), height = players[0].source->height();
    FleetParams fleet = o.fleet;
    fleet.max_peers = std::max<std::uint32_t>(fleet.max_peers, static_cast<std::uint32_t>(players.size() - 1));
    for (std::size_t i = 0; i < players.size(); ++i) {
        Player& p = players[i];
        p.member = std::make_unique<FleetMember>(p.params, static_cast<std::uint16_t>(i), width, height, fleet);
        if (!o.out_dir.empty()) {
            p.merge_maps = std::make_unique<MergeMapKeeper>(width, height);
            p.member->set_merge_observer(p.merge_maps.get());
        }
        p.times.reserve(p.source->size());
        p.poses.reserve(p.source->size());
        if (!advance(p, error)) {
            std::fprintf(stderr, "ratslam fleet: %s\n", error.c_str());
            return 1;
        }
    }

    FleetSummary s;
    std::deque<Message> in_flight;
    std::vector<Delta> published;
    const auto t0 = std::chrono::steady_clock::now();
    double next_idle_t = 0.0;  // set at the first frame
    bool first_frame = true;
    for (;;) {
        // The robot whose next frame comes first (the lowest id on a tie).
        Player* next = nullptr;
        for (Player& p : players)
            if (p.has_frame && (next == nullptr || p.frame.t < next->frame.t)) next = &p;
        if (next == nullptr) break;
        const double now = next->frame.t;
        if (first_frame) next_idle_t = now;
        first_frame = false;
        // Deliver what has arrived by now, in the order it was sent.
        while (!in_flight.empty() && in_flight.front().deliver_at <= now) {
            deliver(in_flight.front(), players);
            in_flight.pop_front();
        }
        const io::Frame& f = next->frame;
        const ImageView view{f.pixels.data(), f.width, f.height, f.width};
        // With visual odometry the camera measures the speeds; a compass
        // still gives the templates their headings.
        Odometry odometry{f.vtrans, f.vrot, f.compass};
        odometry.visual = next->visual_odometry;
        if (f.odometry_gap) {
            next->member->robot().mark_odometry_gap();
            ++next->odometry_gaps;
        }
        const FrameResult r = next->member->process(view, f.t, &odometry);
        next->member->solve_if_at_rest();  // between frames, as the daemon does
        if (r.lost_track) ++next->tracks_lost;
        next->times.push_back(f.t);
        next->poses.push_back(next->member->robot().relative_pose());
        if (r.loop_closure)
            next->closures.push_back(ClosureRecord{f.t, f.index, r.closure_from, r.closure_to});
        report_merges(*next, o.quiet);

        // Every robot publishes: the one that moved, and any that merged
        // on a delivered merge event.
        for (std::size_t from = 0; from < players.size(); ++from)
            send(players[from], from, now + o.latency_s, in_flight, published, s);
        if (!advance(*next, error)) {
            std::fprintf(stderr, "ratslam fleet: %s: %s\n", next->name.c_str(), error.c_str());
            return 1;
        }
        // A robot whose recording is over is still on: its map relaxes as
        // the others' deltas come in, on the daemon's fleet timer.
        for (; next_idle_t <= now; next_idle_t += kIdleTickS)
            for (Player& p : players)
                if (!p.has_frame && &p != next) p.member->idle();
    }
    // The recordings are over; what is still in flight arrives.
    deliver_all(in_flight, players, published, s);
    // Then every robot stands still until its map is settled and it has
    // looked through its unmerged peers' maps, as at the end of a run (at
    // most --settle-frames ticks); a merge found at rest goes to the peers.
    for (; s.settle_ticks < o.settle_frames && !all_settled(players); ++s.settle_ticks) {
        for (Player& p : players) p.member->idle();
        for (std::size_t from = 0; from < players.size(); ++from) send(players[from], from, 0.0, in_flight, published, s);
        deliver_all(in_flight, players, published, s);
    }
    s.settled = all_settled(players);
    s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    for (Player& p : players) {
        report_merges(p, o.quiet);
        FleetRobotSummary r;
        r.name = p.name;
        r.id = p.member->id();
        r.frames = p.times.size();
        r.templates = p.member->map().templates().size();
        r.experiences = p.member->map().experiences().size();
        r.links = p.member->map().experiences().link_count();
        r.loop_closures = static_cast<std::uint32_t>(p.closures.size());
        r.odometry_gaps = p.odometry_gaps;
        r.visual_odometry = p.visual_odometry;
        r.tracks_lost = p.tracks_lost;
        r.merges = p.member->merges();
        r.counters = p.member->counters();
        r.rejected_matches = p.member->rejected_matches();
        const RobotCounters& own = p.member->robot().counters();
        r.closures_gated = own.closures_gated;
        r.switches_doubted = own.switches_doubted;
        r.meetings = p.member->meetings();
        r.digest = structure_digest(p.member->map());
        s.robots.push_back(r);
    }
    s.converged = true;
    for (const FleetRobotSummary& r : s.robots) s.converged = s.converged && r.digest == s.robots.front().digest;

    if (!o.out_dir.empty() && !write_outputs(o, players, s, width, height)) return 1;
    if (!o.quiet) print_summary(s);
    if (summary_out != nullptr) *summary_out = s;
    return 0;
}

int fleet_main(int argc, char** argv) {
    FleetOptions o;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&](const char* name) -> const char* {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "ratslam fleet: %s needs a value\n", name);
                return nullptr;
            }
            return argv[++i];
        };
        if (a == "-h" || a == "--help") {
            usage(stdout);
            return 0;
        } else if (a == "--config" || a == "--out") {
            const char* v = value(a.c_str());
            if (v == nullptr) return 2;
            (a == "--config" ? o.config : o.out_dir) = v;
        } else if (a == "--set") {
            const char* v = value("--set");
            if (v == nullptr || !add_setting("fleet", v, o.settings)) return 2;
        } else if (a == "--merge-matches") {
            const char* v = value("--merge-matches");
            if (v == nullptr || !parse_int_option("fleet", "--merge-matches", v, 1, 1000, o.fleet.evidence.min_matches))
                return 2;
        } else if (a == "--latency") {
            const char* v = value("--latency");
            if (v == nullptr) return 2;
            if (!parse_real(v, 0.0, 3600.0, o.latency_s)) {
                std::fprintf(stderr, "ratslam fleet: --latency expects seconds in 0..3600, got '%s'\n", v);
                return 2;
            }
        } else if (a == "--compass-deg") {
            const char* v = value("--compass-deg");
            if (v == nullptr || !parse_compass_deg("fleet", v, o.fleet.evidence)) return 2;
        } else if (a == "--confirm-m" || a == "--confirm-gap-m" || a == "--confirm-compass-m") {
            const char* v = value(a.c_str());
            if (v == nullptr) return 2;
            double& metres = a == "--confirm-m"           ? o.fleet.confirm_m
                             : a == "--confirm-compass-m" ? o.fleet.confirm_compass_m
                                                          : o.fleet.confirm_gap_m;
            if (!parse_real(v, 0.0, 1000.0, metres)) {
                std::fprintf(stderr, "ratslam fleet: %s expects metres in 0..1000, got '%s'\n", a.c_str(), v);
                return 2;
            }
        } else if (a == "--look-back") {
            const char* v = value("--look-back");
            int n = 0;
            if (v == nullptr || !parse_int_option("fleet", "--look-back", v, 0, 100000, n)) return 2;
            o.fleet.look_back_per_tick = static_cast<std::uint32_t>(n);
        } else if (a == "--evidence-per-frame") {
            const char* v = value("--evidence-per-frame");
            int n = 0;
            if (v == nullptr || !parse_int_option("fleet", "--evidence-per-frame", v, 0, 100000000, n)) return 2;
            o.fleet.evidence_templates_per_frame = static_cast<std::uint32_t>(n);
        } else if (a == "--settle-frames") {
            const char* v = value("--settle-frames");
            if (v == nullptr || !parse_int_option("fleet", "--settle-frames", v, 0, 100000, o.settle_frames)) return 2;
        } else if (a == "--odometry") {
            const char* v = value("--odometry");
            if (v == nullptr || !parse_odometry("fleet", v, o.visual_odometry)) return 2;
        } else if (a == "--quiet") {
            o.quiet = true;
        } else if (!a.empty() && a[0] == '-') {
            std::fprintf(stderr, "ratslam fleet: unknown option '%s'\n", a.c_str());
            usage(stderr);
            return 2;
        } else {
            o.datasets.push_back(a);
        }
    }
    if (o.datasets.size() < 2) {
        usage(stderr);
        return 2;
    }
    return run_fleet(o);
}

}  // namespace ratslam::tools
