// How template matching scales with the number of stored templates (60x10,
// forward camera, vt_shift_match 5, vt_step_match 1: 11 offsets of a 50x10
// window per template), with and without help from the mean pre-filter.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <memory>

#include "bench_world.hpp"
#include "ratslam/local_view.hpp"

namespace ratslam::bench {
namespace {

// The query: a real frame through the configured pipeline (mean ~0.4).
const LocalView& query() {
    static const LocalView lv = [] {
        const Params p = st_lucia_params();
        LocalView v(p.lv, kWidth, kHeight);
        const Panorama world(p.vo, 2007);
        v.make_template(world.frame(0));
        return v;
    }();
    return lv;
}

// Building 100,000 templates takes a while, so the store of the previous
// run is kept: the repetitions of one benchmark run back to back and reuse
// it. Only one store (at most 60 MB of pixels) is alive at a time.
const TemplateStore& store_for(std::uint32_t count, bool close_means) {
    static std::unique_ptr<TemplateStore> store;
    static std::uint32_t built_count = 0;
    static bool built_close = false;
    if (!store || built_count != count || built_close != close_means) {
        store.reset();
        const Params p = st_lucia_params();
        store = std::make_unique<TemplateStore>(count, p.lv.template_x_size, p.lv.template_y_size);
        fill_store(*store, count, close_means, query().current_mean(), close_means ? 11 : 12);
        built_count = count;
        built_close = close_means;
    }
    return *store;
}

// One iteration = one query against the whole store, with the vector SAD
// kernel (kernel:1, the default) or the scalar reference (kernel:0). items_per_second counts
// stored templates searched (including those the filter skips); "compared"
// is how many of them passed the filter and had their differences computed.
void BM_Match_Store(benchmark::State& state) {
    const auto count = static_cast<std::uint32_t>(state.range(0));
    const bool close_means = state.range(1) != 0;
    const TemplateStore& store = store_for(count, close_means);
    LocalView lv = query();
    lv.use_kernel(state.range(2) != 0 ? SadKernel::vector : SadKernel::scalar);
    ViewMatch m;
    for (auto _ : state) {
        m = lv.match(store);
        benchmark::DoNotOptimize(m);
    }
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * count);
    state.counters["templates"] = count;
    state.counters["compared"] =
        passing_mean_filter(store, lv);
    state.counters["best_error"] = m.error;
    state.SetLabel(state.range(2) != 0 ? sad_vector_isa() : "scalar");
}
BENCHMARK(BM_Match_Store)
    ->ArgsProduct({{1000, 10000, 100000}, {1, 0}, {0, 1}})
    ->ArgNames({"templates", "close_means", "kernel"})
    ->Unit(benchmark::kMicrosecond);

// After a merge a fleet robot matches its view once more each frame, against
// the peers' templates only (LocalView::match_others, for MapMeetings). Every
// stored template is robot 0's: skipping robot 1 (skip:1) searches them all,
// as a robot whose store is mostly its peers' would; skipping robot 0
// (skip:0) searches none, a robot before any merge. Set beside
// BM_Match_Store of the same arguments for the cost of the robot check.
void BM_Match_Others(benchmark::State& state) {
    const auto count = static_cast<std::uint32_t>(state.range(0));
    const bool close_means = state.range(1) != 0;
    const TemplateStore& store = store_for(count, close_means);
    const LocalView& lv = query();
    const auto skipped = static_cast<std::uint16_t>(state.range(2) != 0 ? 1 : 0);
    ViewMatch m;
    for (auto _ : state) {
        m = lv.match_others(store, skipped);
        benchmark::DoNotOptimize(m);
    }
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * count);
    state.counters["templates"] = count;
    state.counters["best_error"] = m.error;
}
BENCHMARK(BM_Match_Others)
    ->ArgsProduct({{10000, 100000}, {1, 0}, {1, 0}})
    ->ArgNames({"templates", "close_means", "skip"})
    ->Unit(benchmark::kMicrosecond);

// The same matching spread over T threads (vt_match_threads; vector kernel).
// The main thread's CPU time would hide the workers' share, so this one is
// timed by the wall clock ("Time") and its "CPU" column is the whole
// process's CPU time (all threads): CPU / Time is the cores kept busy.
void BM_Match_Threads(benchmark::State& state) {
    const auto count = static_cast<std::uint32_t>(state.range(0));
    const bool close_means = state.range(1) != 0;
    const TemplateStore& store = store_for(count, close_means);
    LocalView lv = query();
    lv.set_match_threads(static_cast<int>(state.range(2)));
    ViewMatch m;
    for (auto _ : state) {
        m = lv.match(store);
        benchmark::DoNotOptimize(m);
    }
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * count);
    state.counters["templates"] = count;
    state.counters["threads"] = lv.match_threads();
    state.counters["best_error"] = m.error;
}
BENCHMARK(BM_Match_Threads)
    ->ArgsProduct({{1000, 10000, 100000}, {1, 0}, {1, 2, 4}})
    ->ArgNames({"templates", "close_means", "threads"})
    ->UseRealTime()
    ->MeasureProcessCPUTime()
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace ratslam::bench
