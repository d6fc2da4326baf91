// Per-module, per-frame costs at the St Lucia 2007 configuration: one
// benchmark iteration is what that module does for one camera frame.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "bench_world.hpp"
#include "ratslam/delta.hpp"
#include "ratslam/engine.hpp"
#include "ratslam/merge.hpp"

namespace ratslam::bench {
namespace {

const Panorama& panorama() {
    static const Panorama world(st_lucia_params().vo, 2007);
    return world;
}

// LocalView::make_template: crop, 60x10 block averages, normalisation,
// quantisation of one 640x480 frame.
void BM_LocalView_MakeTemplate(benchmark::State& state) {
    const Params p = st_lucia_params();
    LocalView lv(p.lv, kWidth, kHeight);
    const Image image = random_image(kWidth, kHeight, 1);
    for (auto _ : state) {
        lv.make_template(image.view());
        benchmark::DoNotOptimize(lv.current());
        benchmark::ClobberMemory();
    }
}
BENCHMARK(BM_LocalView_MakeTemplate)->Unit(benchmark::kMicrosecond);

// LocalView::match against 1000 stored templates, means all near the query's
// (as vt_normalisation makes them). revisit:0 is a new place: nothing
// matches, so the early exit of the difference rarely fires. revisit:1 has a
// noisy copy of the query in the middle of the store: once it is found every
// later template is abandoned after its first rows.
void BM_LocalView_Match(benchmark::State& state) {
    const Params p = st_lucia_params();
    const bool revisit = state.range(1) != 0;
    const auto count = static_cast<std::uint32_t>(state.range(0));
    LocalView lv(p.lv, kWidth, kHeight);
    lv.make_template(panorama().frame(0));
    TemplateStore store(count, p.lv.template_x_size, p.lv.template_y_size);
    if (!revisit) {
        fill_store(store, count, true, lv.current_mean(), 42);
    } else {
        // The query with +-3 levels of noise stored at index count/2.
        fill_store(store, count / 2, true, lv.current_mean(), 42);
        Rng rng(7);
        std::vector<std::uint8_t> cells(lv.current(), lv.current() + store.cells());
        for (std::uint8_t& c : cells) c = clamp_byte(c + rng.between(-3, 3));
        TemplateStore::Info info;
        info.mean = lv.current_mean();
        store.add(GlobalId{0, store.size()}, cells.data(), info);
        fill_store(store, count - store.size(), true, lv.current_mean(), 43);
    }
    ViewMatch m;
    for (auto _ : state) {
        m = lv.match(store);
        benchmark::DoNotOptimize(m);
    }
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * count);
    state.counters["templates"] = count;
    state.counters["best_error"] = m.error;
}
BENCHMARK(BM_LocalView_Match)
    ->Args({1000, 0})
    ->Args({1000, 1})
    ->ArgNames({"templates", "revisit"})
    ->Unit(benchmark::kMicrosecond);

// A pose cell network with one settled packet, as during a run.
std::unique_ptr<PoseCells> settled_pose_cells(const PoseCellParams& params) {
    auto pc = std::make_unique<PoseCells>(params);
    for (int i = 0; i < 50; ++i) {
        pc->inject(CellPose{12.3f, 17.8f, 9.4f}, 0.1f);
        pc->step(10.0, 0.1, kDt);
    }
    return pc;
}

// A typical car frame: 10 m/s (0.5 cells of 2 m per frame) turning 0.1 rad/s.
constexpr double kVtrans = 10.0, kVrot = 0.1;

// PoseCells::step = attract + path integration.
void BM_PoseCells_Step(benchmark::State& state) {
    auto pc = settled_pose_cells(st_lucia_params().pc);
    for (auto _ : state) {
        pc->step(kVtrans, kVrot, kDt);
        benchmark::DoNotOptimize(pc->activity());
        benchmark::ClobberMemory();
    }
    state.counters["cells"] = static_cast<double>(pc->cell_count());
}
BENCHMARK(BM_PoseCells_Step)->Unit(benchmark::kMicrosecond);

// The two halves of step, to see which one costs.
void BM_PoseCells_Attract(benchmark::State& state) {
    auto pc = settled_pose_cells(st_lucia_params().pc);
    for (auto _ : state) {
        pc->attract();
        benchmark::DoNotOptimize(pc->activity());
        benchmark::ClobberMemory();
    }
}
BENCHMARK(BM_PoseCells_Attract)->Unit(benchmark::kMicrosecond);

void BM_PoseCells_PathIntegrate(benchmark::State& state) {
    auto pc = settled_pose_cells(st_lucia_params().pc);
    for (auto _ : state) {
        pc->path_integrate(kVtrans, kVrot, kDt);
        benchmark::DoNotOptimize(pc->activity());
        benchmark::ClobberMemory();
    }
}
BENCHMARK(BM_PoseCells_PathIntegrate)->Unit(benchmark::kMicrosecond);

void BM_PoseCells_Best(benchmark::State& state) {
    auto pc = settled_pose_cells(st_lucia_params().pc);
    for (auto _ : state) {
        CellPose best = pc->best();
        benchmark::DoNotOptimize(best);
    }
}
BENCHMARK(BM_PoseCells_Best)->Unit(benchmark::kMicrosecond);

// A map like a car's after two laps of a 500-experience loop: 1000
// experiences on a chain (999 links) whose dead-reckoned positions drifted,
// plus a loop closure from every 5th experience of the second lap to its
// twin on the first (100 links): 1099 links. Built into `map`, cleared first.
void build_two_lap_map(ExperienceMap& map) {
    map.clear();
    constexpr int kLap = 500, kCount = 1000;
    constexpr double kRadius = 400.0, kTwoPi = 6.28318530717958647692;
    Rng rng(99);
    auto truth = [&](int k, double& x, double& y, double& th) {
        const double a = kTwoPi * (k % kLap) / kLap;
        x = kRadius * std::sin(a);
        y = kRadius * (1.0 - std::cos(a));
        th = wrap_angle(a);
    };
    double drift = 0.0;
    for (int k = 0; k < kCount; ++k) {
        double x, y, th;
        truth(k, x, y, th);
        drift += 0.002 * (rng.uniform() - 0.3);
        Experience e;
        e.id = GlobalId{0, static_cast<std::uint32_t>(k)};
        e.x = x * (1.0 + drift);
        e.y = y * (1.0 - drift);
        e.th = wrap_angle(th + drift);
        e.template_index = static_cast<std::uint32_t>(k % kLap);
        e.t_created = k * kDt;
        map.add_experience(e);
    }
    std::uint32_t link = 0;
    auto add = [&](int from, int to) {
        double fx, fy, fth, tx, ty, tth;
        truth(from, fx, fy, fth);
        truth(to, tx, ty, tth);
        LinkGeometry g = ExperienceMap::geometry(fx, fy, fth, tx, ty, tth);
        g.d *= 1.0 + 0.05 * (rng.uniform() - 0.5);  // odometry noise
        g.heading += 0.01 * (rng.uniform() - 0.5);
        map.add_link(GlobalId{0, link++}, static_cast<std::uint32_t>(from), static_cast<std::uint32_t>(to), g, 1.0);
    };
    for (int k = 0; k + 1 < kCount; ++k) add(k, k + 1);
    for (int k = kLap; k < kCount; k += 5) add(k, k - kLap);
}

std::unique_ptr<ExperienceMap> two_lap_map(const ExperienceMapParams& params) {
    auto map = std::make_unique<ExperienceMap>(params);
    build_two_lap_map(*map);
    return map;
}

// Arg 0: each link at its own rate (the robot's relaxation); 1: parallel
// links' corrections shared (the offline merge's; here every link's count
// is 1, so this measures the rule's cost alone).
void BM_ExperienceMap_Relax20(benchmark::State& state) {
    auto map = two_lap_map(st_lucia_params().em);
    const std::vector<std::uint32_t> parallel = parallel_link_counts(*map);
    for (auto _ : state) {
        if (state.range(0) == 0)
            map->relax(20);
        else
            map->relax_shared(20, parallel);
        benchmark::ClobberMemory();
    }
    state.counters["experiences"] = map->size();
    state.counters["links"] = map->link_count();
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * 20 * map->link_count());
}
BENCHMARK(BM_ExperienceMap_Relax20)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// Building that map into arenas made once: 1000 add_experience and 1099
// add_link calls. (Making the arenas each time measured the allocator
// instead: 0.3 to 43 ms a map, as page faults came and went.)
void BM_ExperienceMap_BuildTwoLapMap(benchmark::State& state) {
    ExperienceMap map(st_lucia_params().em);
    for (auto _ : state) {
        build_two_lap_map(map);
        benchmark::DoNotOptimize(map.link(0).d);
    }
}
BENCHMARK(BM_ExperienceMap_BuildTwoLapMap)->Unit(benchmark::kMicrosecond);

// The offline merge's count of parallel links, once per merge, on that map.
void BM_ParallelLinkCounts(benchmark::State& state) {
    auto map = two_lap_map(st_lucia_params().em);
    for (auto _ : state) benchmark::DoNotOptimize(parallel_link_counts(*map));
}
BENCHMARK(BM_ParallelLinkCounts)->Unit(benchmark::kMicrosecond);

// VisualOdometry::process: two column profiles (280x160 and 280x165 pixels)
// and two profile comparisons over +-40 columns.
void BM_VisualOdometry_Process(benchmark::State& state) {
    VisualOdometry vo(st_lucia_params().vo, kWidth, kHeight);
    std::uint64_t frame = 0;
    vo.process(panorama().frame(frame++), 0.0);
    for (auto _ : state) {
        Odometry odo = vo.process(panorama().frame(frame++), kDt);
        benchmark::DoNotOptimize(odo);
    }
}
BENCHMARK(BM_VisualOdometry_Process)->Unit(benchmark::kMicrosecond);

// Engine::process for a whole frame (visual odometry, local view, pose cells,
// experience map with 20 relaxation loops) on the panorama drive, after
// kWarmUp frames: more than a lap (621 frames), so the views now repeat and
// the map has stopped growing. The warm engine is kept for the whole run (the
// warm-up costs seconds) and every call continues the same drive.
constexpr std::uint64_t kWarmUp = 700;

struct WarmEngine {
    std::unique_ptr<Engine> engine;
    std::uint64_t frame = 0;
    FrameResult step() {
        const FrameResult r = engine->process(panorama().frame(frame), kDt * static_cast<double>(frame), nullptr);
        ++frame;
        return r;
    }
};

WarmEngine& warm_engine() {
    static WarmEngine warm = [] {
        WarmEngine w{std::make_unique<Engine>(st_lucia_params(), 0, kWidth, kHeight), 0};
        while (w.frame < kWarmUp) w.step();
        return w;
    }();
    return warm;
}

void BM_Engine_Process(benchmark::State& state) {
    WarmEngine& warm = warm_engine();
    const RobotCounters before = warm.engine->robot().counters();
    for (auto _ : state) {
        FrameResult r = warm.step();
        benchmark::DoNotOptimize(r);
    }
    const Engine& engine = *warm.engine;
    const RobotCounters& after = engine.robot().counters();
    state.counters["templates"] = engine.map().templates().size();
    state.counters["experiences"] = engine.map().experiences().size();
    state.counters["links"] = engine.map().experiences().link_count();
    state.counters["new_templates"] =
        benchmark::Counter(after.templates_created - before.templates_created, benchmark::Counter::kAvgIterations);
    state.counters["closures"] =
        benchmark::Counter(after.loop_closures - before.loop_closures, benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_Engine_Process)->Unit(benchmark::kMicrosecond);

// A peer's deltas looked up by GlobalId in a map of N experiences (one
// robot's chain, N - 1 links): each iteration applies a resent experience
// (found: Duplicate), a resent link between two unlinked experiences
// (Duplicate by its id) and a link from an experience not held yet (Missing:
// the lookup misses), as a robot does for retransmissions and for the
// deltas it keeps pending and retries.
void BM_Delta_ApplyLookups(benchmark::State& state) {
    const auto n = static_cast<std::uint32_t>(state.range(0));
    Params p = st_lucia_params();
    p.em.exp_max_experiences = n;
    p.em.exp_max_links = n;
    p.lv.vt_max_templates = 1;
    auto map = std::make_unique<SharedMap>(p);
    const std::vector<std::uint8_t> pixels(static_cast<std::size_t>(map->templates().cells()), 128);
    map->templates().add(GlobalId{0, 0}, pixels.data(), TemplateStore::Info{});
    for (std::uint32_t i = 0; i < n; ++i) {
        Experience e;
        e.id = GlobalId{0, i};
        e.template_index = 0;
        map->add_experience(e);
        if (i > 0) map->experiences().add_link(GlobalId{0, i - 1}, i - 1, i, LinkGeometry{0.3, 0.0, 0.0}, 1.0);
    }
    Delta resent_experience;
    resent_experience.kind = DeltaKind::Experience;
    resent_experience.experience.id = GlobalId{0, n - 1};
    resent_experience.experience.template_id = GlobalId{0, 0};
    Delta resent_link;
    resent_link.kind = DeltaKind::Link;
    resent_link.link = LinkDelta{GlobalId{0, n - 2}, GlobalId{0, 0}, GlobalId{0, n / 2}, 1.0, 0.0, 0.0, 1.0};
    Delta early_link = resent_link;
    early_link.link = LinkDelta{GlobalId{1, 0}, GlobalId{1, 7}, GlobalId{0, 0}, 1.0, 0.0, 0.0, 1.0};
    const MergeTransform t = identity_transform(p.pc.pc_dim_xy, p.pc.pc_dim_th);
    for (auto _ : state) {
        benchmark::DoNotOptimize(apply_delta(*map, resent_experience, t));
        benchmark::DoNotOptimize(apply_delta(*map, resent_link, t));
        benchmark::DoNotOptimize(apply_delta(*map, early_link, t));
    }
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * 3);
}
BENCHMARK(BM_Delta_ApplyLookups)->ArgName("experiences")->Arg(1000)->Arg(10000)->Arg(40000)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace ratslam::bench
