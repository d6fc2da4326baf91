// Each per-frame kernel against its scalar reference, at the St Lucia
// configuration (docs/benchmarks.md, "Kernels"):
//   - the SAD of one stored template at all 11 offsets (sad_scalar, sad_vector);
//   - the pose cells' attractor step with each convolution method, on a
//     settled packet and on activity spread over the whole grid;
//   - one frame of experience-map relaxation (exp_loops 20) on maps of 1k, 10k
//     and 100k experiences, unbounded (OpenRatSLAM) and with the default budget;
//   - beside it, off the per-frame path, the same maps solved at rest by least
//     squares (1k and 10k experiences).
// Template matching against 1k, 10k and 100k stored templates with either SAD
// kernel is BM_Match_Store (bench_matching.cpp).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "bench_world.hpp"
#include "ratslam/engine.hpp"
#include "ratslam/pose_graph.hpp"
#include "ratslam/sad.hpp"

namespace ratslam::bench {
namespace {

// One iteration: the exhaustive comparison of a 60x10 query with one stored
// template, a 50x10 window at each of the 11 offsets (110 rows of 50 cells),
// no early exit. bytes_per_second counts query cells compared.
template <SadKernel kKernel>
void BM_Sad_Template(benchmark::State& state) {
    const Params p = st_lucia_params();
    const int tx = p.lv.template_x_size, ty = p.lv.template_y_size, shift = p.lv.vt_shift_match;
    const int width = tx - 2 * shift;
    Rng rng(3);
    std::vector<std::uint8_t> query(static_cast<std::size_t>(tx * ty)), stored(query.size());
    for (std::uint8_t& c : query) c = static_cast<std::uint8_t>(rng.next() >> 56);
    for (std::uint8_t& c : stored) c = static_cast<std::uint8_t>(rng.next() >> 56);
    for (auto _ : state) {
        std::uint32_t best = 0xFFFFFFFFu;
        for (int offset = 0; offset <= 2 * shift; ++offset) {
            std::uint32_t total = 0;
            for (int y = 0; y < ty; ++y) {
                const std::uint8_t* c = query.data() + y * tx + shift;
                const std::uint8_t* s = stored.data() + y * tx + offset;
                const std::size_t n = static_cast<std::size_t>(width);
                total += kKernel == SadKernel::scalar ? sad_scalar(c, s, n) : sad_vector(c, s, n);
            }
            best = std::min(best, total);
        }
        benchmark::DoNotOptimize(best);
        benchmark::ClobberMemory();
    }
    state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * (2 * shift + 1) * width * ty);
    state.SetLabel(kKernel == SadKernel::scalar ? "scalar" : sad_vector_isa());
}
BENCHMARK_TEMPLATE(BM_Sad_Template, SadKernel::scalar)->Unit(benchmark::kNanosecond);
BENCHMARK_TEMPLATE(BM_Sad_Template, SadKernel::vector)->Unit(benchmark::kNanosecond);

const char* method_name(Convolution method) {
    switch (method) {
        case Convolution::scalar_full_grid: return "scalar_full_grid";
        case Convolution::vector_full_grid: return "vector_full_grid";
        case Convolution::vector_active_region: return "vector_active_region";
    }
    return "?";
}

// PoseCells::attract (excitation, inhibition, global inhibition,
// normalisation) with method:M = 0 scalar full grid, 1 vector full grid,
// 2 vector active region. spread:0 is one settled packet, as in a run;
// spread:1 has activity in every cell (the active region is the whole grid:
// the worst case for the region method). The activity is restored before
// every iteration (outside the timing) so each one does the same work.
void BM_PoseCells_AttractMethod(benchmark::State& state) {
    const auto method = static_cast<Convolution>(state.range(0));
    const bool spread = state.range(1) != 0;
    PoseCells pc(st_lucia_params().pc);
    if (spread) {
        Rng rng(11);
        for (std::size_t i = 0; i < pc.cell_count(); ++i) pc.activity()[i] = static_cast<float>(0.5 + rng.uniform());
    } else {
        for (int i = 0; i < 50; ++i) {
            pc.inject(CellPose{12.3f, 17.8f, 9.4f}, 0.1f);
            pc.step(10.0, 0.1, kDt);
        }
    }
    const std::vector<float> start(pc.activity(), pc.activity() + pc.cell_count());
    pc.use_convolution(method);
    for (auto _ : state) {
        state.PauseTiming();
        std::copy(start.begin(), start.end(), pc.activity());
        state.ResumeTiming();
        pc.attract();
        benchmark::DoNotOptimize(pc.activity());
        benchmark::ClobberMemory();
    }
    state.SetLabel(method_name(method));
}
BENCHMARK(BM_PoseCells_AttractMethod)
    ->ArgsProduct({{0, 1, 2}, {0, 1}})
    ->ArgNames({"method", "spread"})
    ->Unit(benchmark::kMicrosecond);

// A drifted chain of n experiences on a 2 km loop with a closure from every
// 10th experience of the second half to the first half: about 1.1 n links.
std::unique_ptr<ExperienceMap> chain_map(std::uint32_t n, std::uint32_t budget) {
    ExperienceMapParams p = st_lucia_params().em;
    p.exp_max_experiences = n;
    p.exp_max_links = 2 * n;
    p.exp_relax_max_updates = budget;
    auto map = std::make_unique<ExperienceMap>(p);
    constexpr double kRadius = 300.0, kTwoPi = 6.28318530717958647692;
    Rng rng(n);
    auto pose = [&](std::uint32_t k, double& x, double& y, double& th) {
        const double a = kTwoPi * k / n;
        x = kRadius * std::sin(a);
        y = kRadius * (1.0 - std::cos(a));
        th = wrap_angle(a);
    };
    for (std::uint32_t k = 0; k < n; ++k) {
        Experience e;
        pose(k, e.x, e.y, e.th);
        e.x *= 1.0 + 0.01 * rng.uniform();
        map->add_experience(e);
    }
    auto add = [&](std::uint32_t from, std::uint32_t to) {
        double fx, fy, fth, tx, ty, tth;
        pose(from, fx, fy, fth);
        pose(to, tx, ty, tth);
        map->add_link(GlobalId{0, map->link_count()}, from, to, ExperienceMap::geometry(fx, fy, fth, tx, ty, tth), 1.0);
    };
    for (std::uint32_t k = 0; k + 1 < n; ++k) add(k, k + 1);
    for (std::uint32_t k = n / 2; k < n; k += 10) add(k, k - n / 2);
    return map;
}

// One frame's relaxation (relax_bounded(exp_loops = 20)): budget:0 is
// OpenRatSLAM's every link 20 times; budget:100000 the default bound.
// items_per_second counts link updates.
void BM_ExperienceMap_RelaxFrame(benchmark::State& state) {
    const auto n = static_cast<std::uint32_t>(state.range(0));
    const auto budget = static_cast<std::uint32_t>(state.range(1));
    auto map = chain_map(n, budget);
    const int loops = st_lucia_params().em.exp_loops;
    std::uint64_t updates = 0;
    for (auto _ : state) {
        updates += map->relax_bounded(loops);
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(static_cast<std::int64_t>(updates));
    state.counters["links"] = map->link_count();
    state.counters["updates_per_frame"] =
        static_cast<double>(updates) / static_cast<double>(std::max<benchmark::IterationCount>(state.iterations(), 1));
}
BENCHMARK(BM_ExperienceMap_RelaxFrame)
    ->ArgsProduct({{1000, 10000, 100000}, {0, 100000}})
    ->ArgNames({"experiences", "budget"})
    ->Unit(benchmark::kMicrosecond);

// The map solved at rest (solve_pose_graph, exp_solve_at_rest) on the same
// drifted chains: a fresh copy each iteration, so every solve starts from the
// drifted map. Off the per-frame path; compare with RelaxFrame's frame.
void BM_ExperienceMap_SolveAtRest(benchmark::State& state) {
    const auto n = static_cast<std::uint32_t>(state.range(0));
    const auto drifted = chain_map(n, 0);
    const PoseGraphSigmas sigmas = pose_graph_sigmas(ExperienceMapParams{});
    int steps = 0;
    for (auto _ : state) {
        state.PauseTiming();
        ExperienceMap map = *drifted;
        state.ResumeTiming();
        steps = solve_pose_graph(map, sigmas).iterations;
        benchmark::ClobberMemory();
    }
    state.counters["links"] = drifted->link_count();
    state.counters["steps"] = steps;
}
BENCHMARK(BM_ExperienceMap_SolveAtRest)
    ->Arg(1000)
    ->Arg(10000)
    ->Arg(40000)  // the daemon's default exp_max_experiences
    ->ArgNames({"experiences"})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace ratslam::bench
