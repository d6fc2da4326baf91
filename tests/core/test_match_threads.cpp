// Template matching on several threads (vt_match_threads) against one thread:
// the same template, error, shift and relative heading on every store, for
// every store size (empty, fewer templates than threads, thousands), with the
// mean pre-filter passing and refusing, and with ties that only the
// one-thread rule (the first lowest wins) resolves. Also the worker pool
// itself, and a whole drive whose map must be the same byte for byte.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "loop_world.hpp"
#include "ratslam/engine.hpp"
#include "ratslam/local_view.hpp"
#include "ratslam/map_file.hpp"
#include "ratslam/worker_pool.hpp"
#include "test_helpers.hpp"

namespace ratslam {
namespace {

using testing::Rng;

// ---------------------------------------------------------------------------
// The pool.

TEST(WorkerPool, RunsEveryPartOnceAndWaitsForAll) {
    for (unsigned parts : {1u, 2u, 3u, 8u}) {
        WorkerPool pool(parts);
        EXPECT_EQ(pool.parts(), parts);
        struct Job {
            std::vector<int> hits;
            std::thread::id caller;
            bool part0_on_caller = false;
        } job{std::vector<int>(parts, 0), std::this_thread::get_id(), false};
        const WorkerPool::Task task = [](void* c, unsigned part) noexcept {
            auto& j = *static_cast<Job*>(c);
            // Each part writes only its own slot; run() returns after all.
            ++j.hits[part];
            if (part == 0) j.part0_on_caller = std::this_thread::get_id() == j.caller;
        };
        for (int round = 0; round < 200; ++round) ASSERT_TRUE(pool.run(task, &job));
        for (unsigned p = 0; p < parts; ++p) EXPECT_EQ(job.hits[p], 200) << "part " << p << " of " << parts;
        EXPECT_TRUE(job.part0_on_caller);
    }
}

TEST(WorkerPool, StartsAndStopsCleanly) {
    // Pools created and destroyed with and without ever running a job.
    for (int i = 0; i < 50; ++i) {
        WorkerPool idle(3);
        WorkerPool used(2);
        int sum = 0;
        ASSERT_TRUE(used.run([](void* c, unsigned part) noexcept {
            if (part == 0) *static_cast<int*>(c) += 1;
        }, &sum));
        EXPECT_EQ(sum, 1);
    }
}

// ---------------------------------------------------------------------------
// Matching.

struct Geometry {
    int width, height, shift, step;
    bool panoramic;
};

LocalViewParams params_for(const Geometry& g, int threads) {
    LocalViewParams p;
    p.template_x_size = g.width;
    p.template_y_size = g.height;
    p.vt_shift_match = g.shift;
    p.vt_step_match = g.step;
    p.vt_panoramic = g.panoramic ? 1 : 0;
    p.vt_match_threshold = 0.03;  // pre-filter window: the query's mean +- 0.035
    p.vt_match_threads = threads;
    return p;
}

// How the stored templates are made.
enum class Fill {
    random_pass,     // random cells, every mean passes the filter
    random_mixed,    // random cells, about half the means fail the filter
    all_fail,        // every mean fails: no match at all
    copies,          // random, plus near copies of the query at n/5, n/2, 4n/5: a three-way tie
    copies_first_fails,  // the same, but the first copy's mean fails the filter
    constant,        // every cell 128: every template and offset ties
    best_in_last,    // random, one near copy in the last template
};

const char* name_of(Fill f) {
    switch (f) {
        case Fill::random_pass: return "random_pass";
        case Fill::random_mixed: return "random_mixed";
        case Fill::all_fail: return "all_fail";
        case Fill::copies: return "copies";
        case Fill::copies_first_fails: return "copies_first_fails";
        case Fill::constant: return "constant";
        case Fill::best_in_last: return "best_in_last";
    }
    return "?";
}

void fill_store(TemplateStore& store, std::uint32_t n, Fill fill, const LocalView& query, Rng& rng) {
    store.clear();
    const std::size_t cells = static_cast<std::size_t>(store.cells());
    std::vector<std::uint8_t> px(cells);
    const std::uint32_t copies[3] = {n / 5, n / 2, (4 * n) / 5};
    for (std::uint32_t t = 0; t < n; ++t) {
        TemplateStore::Info info;
        info.mean = query.current_mean();
        for (std::uint8_t& b : px) b = static_cast<std::uint8_t>(rng.next() >> 56);
        bool copy = false;
        if (fill == Fill::copies || fill == Fill::copies_first_fails)
            copy = t == copies[0] || t == copies[1] || t == copies[2];
        if (fill == Fill::best_in_last) copy = t + 1 == n;
        if (copy) {
            // The query with one cell changed: the same SAD at every copy.
            std::memcpy(px.data(), query.current(), cells);
            px[cells / 3] = static_cast<std::uint8_t>(px[cells / 3] ^ 0x5);
        }
        if (fill == Fill::constant) std::memset(px.data(), 128, cells);
        const bool fails = fill == Fill::all_fail || (fill == Fill::random_mixed && (rng.next() & 1) != 0) ||
                           (fill == Fill::copies_first_fails && t == copies[0]);
        if (fails) info.mean += (rng.next() & 1) != 0 ? 0.2f : -0.2f;
        ASSERT_NE(store.add(GlobalId{0, t}, px.data(), info), kNone);
    }
}

void expect_same(const ViewMatch& got, const ViewMatch& want, const std::string& what) {
    EXPECT_EQ(got.index, want.index) << what;
    EXPECT_EQ(got.error, want.error) << what;
    EXPECT_EQ(got.shift, want.shift) << what;
    EXPECT_EQ(got.relative_heading, want.relative_heading) << what;
}

class MatchOnThreads : public ::testing::TestWithParam<Geometry> {};

TEST_P(MatchOnThreads, EqualsOneThreadOnEveryStore) {
    const Geometry g = GetParam();
    LocalView one(params_for(g, 1), g.width, g.height);
    ASSERT_EQ(one.match_threads(), 1u);
    std::vector<std::unique_ptr<LocalView>> many;
    for (int threads : {2, 3, 4, 7}) {
        many.push_back(std::make_unique<LocalView>(params_for(g, threads), g.width, g.height));
        ASSERT_EQ(many.back()->match_threads(), static_cast<unsigned>(threads));
    }
    Rng rng(static_cast<std::uint64_t>(g.width * 7919 + g.height * 31 + (g.panoramic ? 1 : 0)));
    TemplateStore store(1237, g.width, g.height);
    const std::uint32_t sizes[] = {0, 1, 2, 3, 5, 6, 7, 64, 1000, 1237};
    const Fill fills[] = {Fill::random_pass, Fill::random_mixed, Fill::all_fail,    Fill::copies,
                          Fill::copies_first_fails, Fill::constant, Fill::best_in_last};
    int ties_checked = 0;
    for (std::uint32_t n : sizes) {
        for (Fill fill : fills) {
            const testing::Image frame = testing::random_image(g.width, g.height, rng.next());
            one.make_template(frame.view());
            fill_store(store, n, fill, one, rng);
            for (SadKernel kernel : {SadKernel::vector, SadKernel::scalar}) {
                one.use_kernel(kernel);
                const ViewMatch want = one.match(store);
                // What the store was built to give, so the comparison means something.
                if (n == 0 || fill == Fill::all_fail) {
                    EXPECT_EQ(want.index, kNone);
                }
                if (n > 0 && fill == Fill::constant) {
                    EXPECT_EQ(want.index, 0u);  // the first of all equals
                    ++ties_checked;
                }
                if (n >= 5 && fill == Fill::copies) {
                    EXPECT_EQ(want.index, n / 5);
                    ++ties_checked;
                }
                if (n >= 5 && fill == Fill::copies_first_fails) {
                    EXPECT_EQ(want.index, n / 2);
                }
                if (n >= 2 && fill == Fill::best_in_last) {
                    EXPECT_EQ(want.index, n - 1);
                }
                for (const auto& lv : many) {
                    lv->use_kernel(kernel);
                    const std::string what = std::string(name_of(fill)) + ", " + std::to_string(n) + " templates, " +
                                             std::to_string(lv->match_threads()) + " threads, " +
                                             (kernel == SadKernel::vector ? "vector" : "scalar");
                    // The view given explicitly (as merging does) and the current one.
                    expect_same(lv->match(one.current(), one.current_mean(), store), want, what);
                }
            }
        }
    }
    EXPECT_GT(ties_checked, 0);
}

INSTANTIATE_TEST_SUITE_P(Threads, MatchOnThreads,
                         ::testing::Values(Geometry{60, 10, 5, 1, false},  // St Lucia
                                           Geometry{37, 5, 4, 2, false},   // odd width, step 2
                                           Geometry{40, 6, 0, 1, true},    // panoramic
                                           Geometry{33, 3, 0, 3, true}),   // panoramic, step 3
                         [](const ::testing::TestParamInfo<Geometry>& param_info) {
                             const Geometry& g = param_info.param;
                             return std::string(g.panoramic ? "panoramic_" : "forward_") + std::to_string(g.width) +
                                    "x" + std::to_string(g.height) + "_step" + std::to_string(g.step);
                         });

// Ties between ranges in every position: two equal best templates, the first
// one at every index and the second in every later range. A reduction or an
// early-exit bound that let a later range win a tie fails here.
TEST(MatchOnThreads, FirstOfTwoEqualTemplatesWinsWhereverTheyAre) {
    const Geometry g{24, 4, 2, 1, false};
    LocalView one(params_for(g, 1), g.width, g.height);
    LocalView four(params_for(g, 4), g.width, g.height);
    Rng rng(99);
    const testing::Image frame = testing::random_image(g.width, g.height, 5);
    one.make_template(frame.view());
    const std::uint32_t n = 40;
    TemplateStore store(n, g.width, g.height);
    const std::size_t cells = static_cast<std::size_t>(store.cells());
    std::vector<std::vector<std::uint8_t>> random(n, std::vector<std::uint8_t>(cells));
    for (auto& r : random)
        for (std::uint8_t& b : r) b = static_cast<std::uint8_t>(rng.next() >> 56);
    std::vector<std::uint8_t> best(one.current(), one.current() + cells);
    best[3] = static_cast<std::uint8_t>(best[3] ^ 0x9);
    int cases = 0;
    for (std::uint32_t first = 0; first < n; ++first)
        for (std::uint32_t second = first + 1; second < n; second += 3) {
            store.clear();
            for (std::uint32_t t = 0; t < n; ++t) {
                TemplateStore::Info info;
                info.mean = one.current_mean();
                store.add(GlobalId{0, t}, t == first || t == second ? best.data() : random[t].data(), info);
            }
            const ViewMatch want = one.match(store);
            ASSERT_EQ(want.index, first);
            for (int repeat = 0; repeat < 3; ++repeat)  // different interleavings of the threads
                expect_same(four.match(one.current(), one.current_mean(), store), want,
                            "copies at " + std::to_string(first) + " and " + std::to_string(second));
            ++cases;
        }
    EXPECT_GT(cases, 200);
}

TEST(MatchOnThreads, CopiesAndMovesKeepMatchingTheSame) {
    const Geometry g{40, 6, 0, 1, true};
    LocalView lv(params_for(g, 3), g.width, g.height);
    Rng rng(3);
    const testing::Image frame = testing::random_image(g.width, g.height, 11);
    lv.make_template(frame.view());
    TemplateStore store(300, g.width, g.height);
    fill_store(store, 300, Fill::copies, lv, rng);
    LocalView single = lv;
    single.set_match_threads(1);
    EXPECT_EQ(single.match_threads(), 1u);
    const ViewMatch want = single.match(store);
    ASSERT_EQ(want.index, 60u);

    const LocalView copy = lv;  // a pool of its own
    EXPECT_EQ(copy.match_threads(), 3u);
    expect_same(copy.match(store), want, "copy");
    expect_same(lv.match(store), want, "original after the copy");
    LocalView assigned = single;
    assigned = lv;
    EXPECT_EQ(assigned.match_threads(), 3u);
    expect_same(assigned.match(store), want, "copy-assigned");
    LocalView moved = std::move(assigned);
    EXPECT_EQ(moved.match_threads(), 3u);
    expect_same(moved.match(store), want, "moved");
    moved.set_match_threads(0);  // one per core
    EXPECT_GE(moved.match_threads(), 1u);
    expect_same(moved.match(store), want, "one thread per core");
}

// Two threads matching with the same LocalView at once: one of them gets the
// pool, the other matches alone; both get the right answer.
TEST(MatchOnThreads, ConcurrentCallersOnOneLocalView) {
    const Geometry g{60, 10, 5, 1, false};
    LocalView lv(params_for(g, 2), g.width, g.height);
    Rng rng(8);
    const testing::Image frame = testing::random_image(g.width, g.height, 12);
    lv.make_template(frame.view());
    TemplateStore store(500, g.width, g.height);
    fill_store(store, 500, Fill::copies, lv, rng);
    LocalView single = lv;
    single.set_match_threads(1);
    const ViewMatch want = single.match(store);
    std::atomic<int> wrong{0};
    auto worker = [&] {
        for (int i = 0; i < 30; ++i) {
            const ViewMatch m = lv.match(store);
            if (m.index != want.index || m.error != want.error || m.shift != want.shift) ++wrong;
        }
    };
    std::thread a(worker), b(worker);
    a.join();
    b.join();
    EXPECT_EQ(wrong.load(), 0);
}

TEST(MatchOnThreads, ThreadCountIsValidated) {
    Params p = testing::LoopWorld::params();
    for (int ok : {0, 1, 2, 64}) {
        p.lv.vt_match_threads = ok;
        EXPECT_FALSE(validate(p, 0, 0)) << ok;
    }
    for (int bad : {-1, 65}) {
        p.lv.vt_match_threads = bad;
        const ParamError e = validate(p, 0, 0);
        ASSERT_TRUE(e) << bad;
        EXPECT_STREQ(e.key, "vt_match_threads");
    }
}

// A whole drive (templates, pose cells, experience map, closures) with 3
// matching threads gives the same map file, byte for byte, as with one.
TEST(MatchOnThreads, DriveGivesTheSameMapFile) {
    testing::LoopWorld world;
    world.odo_scale = 1.05;
    world.vrot_bias = 0.04;
    std::vector<std::uint8_t> maps[2];
    std::vector<FrameResult> results[2];
    for (int run = 0; run < 2; ++run) {
        Params p = testing::LoopWorld::params();
        p.lv.vt_match_threads = run == 0 ? 1 : 3;
        auto engine = std::make_unique<Engine>(p, 0, world.width, world.height);
        ASSERT_EQ(engine->robot().local_view().match_threads(), run == 0 ? 1u : 3u);
        const Odometry odo = world.odometry();
        for (int i = 0; i < 3 * world.places; ++i) {
            const testing::Image img = world.frame(i);
            results[run].push_back(engine->process(img.view(), i * world.dt, &odo));
        }
        EXPECT_GT(engine->robot().counters().loop_closures, 0u);
        maps[run] = encode_map(engine->robot(), world.width, world.height);
    }
    ASSERT_EQ(results[0].size(), results[1].size());
    for (std::size_t i = 0; i < results[0].size(); ++i)
        expect_same(results[1][i].view, results[0][i].view, "frame " + std::to_string(i));
    EXPECT_TRUE(maps[0] == maps[1]) << "map files differ";
}

}  // namespace
}  // namespace ratslam
