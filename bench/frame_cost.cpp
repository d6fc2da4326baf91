// ratslam_frame_cost [warm_up_frames] [measured_frames] [stored_templates] [vector|scalar] [match_threads]
//
// Drives an Engine at the St Lucia configuration through the same panorama
// as BM_Engine_Process: warm_up_frames (default 700) to build a map, then
// measured_frames (default 200) more. Under callgrind with
// --instr-atstart=no only the measured frames are instrumented, so
// total Ir / measured_frames is the instruction count of one frame:
//
//   valgrind --tool=callgrind --instr-atstart=no ratslam_frame_cost 700 200
//
// stored_templates (default 0) pre-fills the template store with that many
// random templates whose means pass the pre-filter (as vt_normalisation makes
// them) but that match nothing, so every frame searches a store of that size.
// The last argument picks the kernels: vector (default: SIMD SAD, pose-cell
// convolution over the active region) or scalar (the reference kernels).
// match_threads (default 1) is vt_match_threads; callgrind counts the
// instructions of every thread, so the count with N threads against the one
// with 1 is the extra work of splitting the search (valgrind runs the threads
// one at a time, so how much the shared early-exit bound helps can vary a
// little from run to run).
#include <valgrind/callgrind.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "bench_world.hpp"
#include "ratslam/engine.hpp"

int main(int argc, char** argv) {
    using namespace ratslam;
    using namespace ratslam::bench;
    const std::uint64_t warm_up = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 700;
    const std::uint64_t measured = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 200;
    const auto stored = static_cast<std::uint32_t>(argc > 3 ? std::strtoul(argv[3], nullptr, 10) : 0);
    const bool scalar = argc > 4 && std::strcmp(argv[4], "scalar") == 0;
    const int threads = argc > 5 ? std::atoi(argv[5]) : 1;

    Params p = st_lucia_params();
    p.lv.vt_max_templates = std::max<std::uint32_t>(p.lv.vt_max_templates, stored + 1000);
    p.lv.vt_match_threads = threads;
    const Panorama world(p.vo, 2007);
    auto engine = std::make_unique<Engine>(p, 0, kWidth, kHeight);
    if (scalar) {
        engine->robot().local_view().use_kernel(SadKernel::scalar);
        engine->robot().pose_cells().use_convolution(Convolution::scalar_full_grid);
    }
    // The real views' mean after vt_normalisation 0.4.
    fill_store(engine->map().templates(), stored, true, 0.4f, 5);
    std::uint64_t frame = 0;
    for (; frame < warm_up; ++frame) engine->process(world.frame(frame), kDt * static_cast<double>(frame), nullptr);

    const RobotCounters before = engine->robot().counters();
    CALLGRIND_START_INSTRUMENTATION;
    for (std::uint64_t i = 0; i < measured; ++i, ++frame)
        engine->process(world.frame(frame), kDt * static_cast<double>(frame), nullptr);
    CALLGRIND_STOP_INSTRUMENTATION;
    const RobotCounters& after = engine->robot().counters();

    std::printf("kernels %s\n", scalar ? "scalar" : sad_vector_isa());
    std::printf("match_threads %u\n", engine->robot().local_view().match_threads());
    std::printf("warm_up_frames %llu\nmeasured_frames %llu\n", static_cast<unsigned long long>(warm_up),
                static_cast<unsigned long long>(measured));
    std::printf("templates %u\nexperiences %u\nlinks %u\n", engine->map().templates().size(),
                engine->map().experiences().size(), engine->map().experiences().link_count());
    std::printf("new_templates_measured %u\nloop_closures_measured %u\n",
                after.templates_created - before.templates_created, after.loop_closures - before.loop_closures);
    return 0;
}
