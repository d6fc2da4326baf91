// What being a fleet member adds to a robot's frame (FleetMember,
// core/fleet.hpp), at the St Lucia 2007 configuration on the panorama drive:
// a frame with one unmerged peer (the view matched against the peer's
// templates, for evidence), a frame standing still (the look back: up to
// look_back_per_tick of the peer's experiences matched against the robot's
// own templates), an idle tick at rest while the look goes on, and a frame
// with four unmerged peers, with and without evidence_templates_per_frame
// letting them take turns. Each against the same frame without it, in one
// run (docs/benchmarks.md).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <memory>
#include <vector>

#include "bench_world.hpp"
#include "ratslam/delta.hpp"
#include "ratslam/fleet.hpp"

namespace ratslam::bench {
namespace {

// The peer mapped elsewhere: kPeerPlaces random templates, one experience on
// each, in a chain of 0.5 m links. None matches the panorama's views, so no
// run of evidence ever stands and the peer stays unmerged: every frame pays
// the evidence, and a look back goes through all of its experiences. Their
// means are all 0.4, where vt_normalisation puts real templates' (and the
// panorama's), so the matcher's mean pre-filter lets every one through: the
// realistic case, and the worst (BM_Match_Store close_means:1).
constexpr std::uint32_t kPeerPlaces = 4000;
constexpr std::uint64_t kWarmUp = 700;  // frames: past one lap, the map has stopped growing

const Panorama& drive() {
    static const Panorama world(st_lucia_params().vo, 2007);
    return world;
}

std::unique_ptr<SharedMap> peer_map(const Params& p, std::uint16_t robot) {
    auto map = std::make_unique<SharedMap>(p);
    Rng rng(76 + robot);
    std::vector<std::uint8_t> cells(static_cast<std::size_t>(map->templates().cells()));
    for (std::uint32_t i = 0; i < kPeerPlaces; ++i) {
        TemplateStore::Info info;
        make_stored_template(rng, 0.4, cells, info);
        map->templates().add(GlobalId{robot, i}, cells.data(), info);
        Experience e;
        e.id = GlobalId{robot, i};
        e.template_index = i;
        e.x = 0.5 * i;
        e.t_created = 0.1 * i;
        map->add_experience(e);
        if (i > 0) map->experiences().add_link(GlobalId{robot, i - 1}, i - 1, i, LinkGeometry{0.5, 0.0, 0.0}, 1.0);
    }
    return map;
}

Params fleet_params() {
    Params p = st_lucia_params();
    p.lv.vt_max_templates = 20000;
    p.em.exp_max_experiences = 20000;
    p.em.exp_max_links = 40000;
    return p;
}

// A member past its warm-up on the panorama drive, with its peers' whole maps
// received (robots 1 to `peers`).
struct Member {
    std::unique_ptr<FleetMember> member;
    std::uint64_t frame = 0;

    Member(std::uint16_t peers, std::uint32_t look_back_per_tick, std::uint32_t evidence_templates_per_frame = 20000) {
        const Params p = fleet_params();
        FleetParams fleet;
        fleet.look_back_per_tick = look_back_per_tick;
        fleet.evidence_templates_per_frame = evidence_templates_per_frame;
        member = std::make_unique<FleetMember>(p, 0, kWidth, kHeight, fleet);
        for (std::uint16_t robot = 1; robot <= peers; ++robot) {
            const std::unique_ptr<SharedMap> peer = peer_map(p, robot);
            DeltaCursor cursor;
            std::vector<Delta> deltas;
            collect_deltas(*peer, robot, cursor, deltas);
            for (const Delta& d : deltas) member->receive(d);
        }
        while (frame < kWarmUp) drive_on();
    }
    FrameResult drive_on() {
        const FrameResult r = member->process(drive().frame(frame), kDt * static_cast<double>(frame), nullptr);
        ++frame;
        return r;
    }
    // Parked where the drive stopped: the same view, no motion.
    FrameResult parked() {
        static const Odometry still{0.0, 0.0};
        const FrameResult r = member->process(drive().frame(kWarmUp), kDt * static_cast<double>(frame), &still);
        ++frame;
        return r;
    }
};

void report(benchmark::State& state, const FleetMember& m) {
    state.counters["templates"] = m.map().templates().size();
    state.counters["merges"] = static_cast<double>(m.merges().size());
    state.counters["looking"] = m.looking_back() ? 1 : 0;  // 1: the look was on until the end
    state.counters["deferred"] = static_cast<double>(m.counters().evidence_deferred);
}

// Driving on: arg 0 no peer, 1 one unmerged peer of kPeerPlaces places.
void BM_Fleet_Frame(benchmark::State& state) {
    static Member alone(0, 4), with_peer(1, 4);
    Member& m = state.range(0) == 0 ? alone : with_peer;
    for (auto _ : state) {
        FrameResult r = m.drive_on();
        benchmark::DoNotOptimize(r);
    }
    report(state, *m.member);
}
BENCHMARK(BM_Fleet_Frame)->ArgName("peers")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// Driving on with four unmerged peers of kPeerPlaces places each: arg is
// evidence_templates_per_frame, 0 (no limit: all four every frame) or
// kPeerPlaces (one peer a frame, in turn).
void BM_Fleet_FourPeersFrame(benchmark::State& state) {
    static Member all(4, 4, 0), in_turn(4, 4, kPeerPlaces);
    Member& m = state.range(0) == 0 ? all : in_turn;
    for (auto _ : state) {
        FrameResult r = m.drive_on();
        benchmark::DoNotOptimize(r);
    }
    report(state, *m.member);
}
BENCHMARK(BM_Fleet_FourPeersFrame)
    ->ArgName("evidence_per_frame")
    ->Arg(0)
    ->Arg(kPeerPlaces)
    ->Unit(benchmark::kMicrosecond);

// Standing still with the unmerged peer: arg is look_back_per_tick (0: no
// look back). Fixed iterations, so the look (kPeerPlaces / 4 frames) is not
// over before the measurement is, over 5 repetitions too.
void BM_Fleet_StillFrame(benchmark::State& state) {
    static Member no_look(1, 0), looking(1, 4);
    Member& m = state.range(0) == 0 ? no_look : looking;
    static bool parked_for_a_second = false;
    if (!parked_for_a_second) {  // 1 s still before a frame looks back
        for (int i = 0; i < 11; ++i) {
            no_look.parked();
            looking.parked();
        }
        parked_for_a_second = true;
    }
    for (auto _ : state) {
        FrameResult r = m.parked();
        benchmark::DoNotOptimize(r);
    }
    report(state, *m.member);
}
BENCHMARK(BM_Fleet_StillFrame)->ArgName("look_back")->Arg(0)->Arg(4)->Iterations(150)->Unit(benchmark::kMicrosecond);

// An idle tick at rest (no frame) while the look goes on, and once it is
// over and the map settled.
void BM_Fleet_IdleTick(benchmark::State& state) {
    static Member looking(1, 4), done(1, 4);
    static bool settled = false;
    if (!settled) {
        for (int i = 0; i < 100000 && !done.member->settled(); ++i) done.member->idle();
        settled = true;
    }
    Member& m = state.range(0) == 0 ? looking : done;
    for (auto _ : state) benchmark::DoNotOptimize(m.member->idle());
    state.counters["settled"] = m.member->settled() ? 1 : 0;
    state.counters["looking"] = m.member->looking_back() ? 1 : 0;
}
BENCHMARK(BM_Fleet_IdleTick)->ArgName("settled")->Arg(0)->Arg(1)->Iterations(150)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace ratslam::bench
