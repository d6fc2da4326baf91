// The vector SAD kernel against the scalar reference, and template matching
// with one kernel against the other. Part of core_tests, so it also runs
// cross-built under qemu for aarch64 and armhf (NEON there).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "ratslam/local_view.hpp"
#include "ratslam/sad.hpp"
#include "test_helpers.hpp"

namespace ratslam {
namespace {

using testing::Rng;

// Spare bytes around the runs, so every start alignment can be tried.
constexpr std::size_t kSlack = 32;

std::vector<std::uint8_t> random_bytes(Rng& rng, std::size_t n) {
    std::vector<std::uint8_t> v(n);
    for (std::uint8_t& b : v) b = static_cast<std::uint8_t>(rng.next() >> 56);
    return v;
}

// Known answer, so the reference itself is checked and not only the agreement.
TEST(Sad, ScalarKernelSumsAbsoluteDifferences) {
    const std::uint8_t a[5] = {0, 255, 10, 200, 7};
    const std::uint8_t b[5] = {255, 0, 13, 190, 7};
    EXPECT_EQ(sad_scalar(a, b, 5), 255u + 255u + 3u + 10u + 0u);
    EXPECT_EQ(sad_vector(a, b, 5), 255u + 255u + 3u + 10u + 0u);
    EXPECT_EQ(sad_vector(a, b, 0), 0u);
}

// Every length from 0 to 300 (all tails after 16- and 8-byte blocks), every
// start offset 0..15 of either operand, random bytes.
TEST(Sad, VectorEqualsScalarForEveryLengthAndAlignment) {
    Rng rng(2024);
    const std::vector<std::uint8_t> a = random_bytes(rng, 300 + kSlack);
    const std::vector<std::uint8_t> b = random_bytes(rng, 300 + kSlack);
    std::size_t checked = 0;
    for (std::size_t n = 0; n <= 300; ++n)
        for (std::size_t oa = 0; oa < 16; ++oa)
            for (std::size_t ob = 0; ob < 16; ob += 5) {
                ASSERT_EQ(sad_vector(a.data() + oa, b.data() + ob, n), sad_scalar(a.data() + oa, b.data() + ob, n))
                    << "n " << n << " offsets " << oa << ", " << ob << " (" << sad_vector_isa() << ")";
                ++checked;
            }
    EXPECT_EQ(checked, 301u * 16u * 4u);
}

// The largest difference everywhere, on runs long enough that 16-bit lanes
// (NEON) would overflow if they were not flushed: 255 * n exactly.
TEST(Sad, LongRunsOfLargestDifferencesDoNotOverflow) {
    for (std::size_t n : {2047u, 2048u, 2049u, 4096u + 24u, 40000u + 3u}) {
        const std::vector<std::uint8_t> zeros(n, 0), full(n, 255);
        EXPECT_EQ(sad_vector(zeros.data(), full.data(), n), 255u * n) << n;
        EXPECT_EQ(sad_vector(full.data(), zeros.data(), n), 255u * n) << n;
        EXPECT_EQ(sad_scalar(full.data(), zeros.data(), n), 255u * n) << n;
    }
}

TEST(Sad, ReportsTheInstructionSetOfThisBuild) {
    const std::string isa = sad_vector_isa();
#if defined(__aarch64__) || defined(__ARM_NEON)
    EXPECT_EQ(isa, "neon");
#elif defined(__x86_64__)
    EXPECT_EQ(isa, "sse2");
#else
    EXPECT_FALSE(isa.empty());
#endif
}

// Whole searches: the best template, its error and its shift are the same
// with either kernel, for forward (shifted window) and panoramic (circular)
// matching, with and without a good match in the store (which decides how
// often the early exit fires).
struct StoreCase {
    int width, height, shift, step;
    bool panoramic;
};

class MatchWithEitherKernel : public ::testing::TestWithParam<StoreCase> {};

TEST_P(MatchWithEitherKernel, FindsTheSameBestTemplate) {
    const StoreCase c = GetParam();
    LocalViewParams p;
    p.template_x_size = c.width;
    p.template_y_size = c.height;
    p.vt_shift_match = c.shift;
    p.vt_step_match = c.step;
    p.vt_panoramic = c.panoramic ? 1 : 0;
    p.vt_match_threshold = 1.0;  // the mean pre-filter lets everything through
    LocalView lv(p, c.width, c.height);
    Rng rng(static_cast<std::uint64_t>(c.width * 131 + c.height));
    TemplateStore store(400, c.width, c.height);
    for (int query = 0; query < 20; ++query) {
        const testing::Image frame = testing::random_image(c.width, c.height, rng.next());
        lv.make_template(frame.view());
        store.clear();
        const std::size_t cells = static_cast<std::size_t>(store.cells());
        for (std::uint32_t t = 0; t < store.capacity(); ++t) {
            std::vector<std::uint8_t> px = random_bytes(rng, cells);
            if (query % 2 == 1 && t == 200) {
                // A near copy of the query: the early exit then prunes hard.
                std::memcpy(px.data(), lv.current(), cells);
                px[cells / 2] = static_cast<std::uint8_t>(px[cells / 2] ^ 0x3);
            }
            TemplateStore::Info info;
            info.mean = lv.current_mean();
            store.add(GlobalId{0, t}, px.data(), info);
        }
        lv.use_kernel(SadKernel::scalar);
        const ViewMatch scalar = lv.match(store);
        lv.use_kernel(SadKernel::vector);
        const ViewMatch vector = lv.match(store);
        ASSERT_NE(scalar.index, kNone);
        EXPECT_EQ(vector.index, scalar.index) << "query " << query;
        EXPECT_EQ(vector.error, scalar.error) << "query " << query;
        EXPECT_EQ(vector.shift, scalar.shift) << "query " << query;
        EXPECT_EQ(vector.relative_heading, scalar.relative_heading) << "query " << query;
        if (query % 2 == 1) {
            EXPECT_EQ(scalar.index, 200u);
        }
        for (int offset = 0; offset < (c.panoramic ? c.width : 2 * c.shift + 1); ++offset) {
            lv.use_kernel(SadKernel::scalar);
            const float d_scalar = lv.difference(lv.current(), store.pixels(7), offset);
            lv.use_kernel(SadKernel::vector);
            EXPECT_EQ(lv.difference(lv.current(), store.pixels(7), offset), d_scalar) << offset;
        }
    }
}

INSTANTIATE_TEST_SUITE_P(Sad, MatchWithEitherKernel,
                         ::testing::Values(StoreCase{60, 10, 5, 1, false},   // St Lucia
                                           StoreCase{37, 5, 4, 2, false},    // odd width, step 2
                                           StoreCase{64, 4, 0, 1, false},    // no shift
                                           StoreCase{40, 6, 0, 1, true},     // panoramic
                                           StoreCase{33, 3, 0, 3, true}));   // panoramic, odd

}  // namespace
}  // namespace ratslam
