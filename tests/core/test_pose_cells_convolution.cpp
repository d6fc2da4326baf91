// The vector convolutions of the pose cells (whole grid and active region)
// against the scalar full-grid reference: bit for bit, on dense and sparse
// random activity, packets across the wrap-around, odd and even kernels. Part
// of core_tests, so it also runs cross-built under qemu (NEON on ARM).
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "ratslam/pose_cells.hpp"
#include "test_helpers.hpp"

namespace ratslam {
namespace {

using testing::Rng;

constexpr Convolution kVectorMethods[] = {Convolution::vector_full_grid, Convolution::vector_active_region};

struct Grid {
    int xy, th, excite_width, inhibit_width;
};

PoseCellParams params_for(const Grid& g) {
    PoseCellParams p;
    p.pc_dim_xy = g.xy;
    p.pc_dim_th = g.th;
    p.pc_w_e_dim = g.excite_width;
    p.pc_w_i_dim = g.inhibit_width;
    return p;
}

// Non-negative activity (as the network's) in a box of the given size at a
// random place, wrapping on every axis; zeros elsewhere. density 1 fills the
// box, lower leaves random holes.
std::vector<float> random_box(Rng& rng, const Grid& g, int bx, int by, int bt, double density) {
    std::vector<float> a(static_cast<std::size_t>(g.xy) * static_cast<std::size_t>(g.xy) * static_cast<std::size_t>(g.th),
                         0.0f);
    const int x0 = rng.below(g.xy), y0 = rng.below(g.xy), t0 = rng.below(g.th);
    for (int t = 0; t < bt; ++t)
        for (int y = 0; y < by; ++y)
            for (int x = 0; x < bx; ++x) {
                if (rng.uniform() >= density) continue;
                const std::size_t i = (static_cast<std::size_t>((t0 + t) % g.th) * static_cast<std::size_t>(g.xy) +
                                       static_cast<std::size_t>((y0 + y) % g.xy)) *
                                          static_cast<std::size_t>(g.xy) +
                                      static_cast<std::size_t>((x0 + x) % g.xy);
                a[i] = static_cast<float>(rng.uniform() * 1e-2);
            }
    return a;
}

bool bit_equal(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

std::size_t first_difference(const std::vector<float>& a, const std::vector<float>& b) {
    for (std::size_t i = 0; i < a.size(); ++i)
        if (std::memcmp(&a[i], &b[i], sizeof(float)) != 0) return i;
    return a.size();
}

// Both convolutions with `method`, from the same input.
void convolve_with(PoseCells& pc, Convolution method, const std::vector<float>& in, std::vector<float>& excited,
                   std::vector<float>& inhibited) {
    pc.use_convolution(method);
    excited.assign(in.size(), -1.0f);  // garbage, so unwritten cells show
    inhibited.assign(in.size(), -1.0f);
    pc.excite(in.data(), excited.data());
    pc.inhibit(in.data(), inhibited.data());
}

class ConvolutionMethods : public ::testing::TestWithParam<Grid> {};

TEST_P(ConvolutionMethods, VectorEqualsScalarOnSparseAndDenseActivity) {
    const Grid g = GetParam();
    PoseCells pc(params_for(g));
    Rng rng(static_cast<std::uint64_t>(g.xy * 1000 + g.th * 10 + g.excite_width));
    // Box sizes from one cell to the whole grid, full and with holes.
    const int boxes[][3] = {{1, 1, 1}, {3, 4, 2}, {7, 7, 7}, {g.xy - 3, 5, 9}, {5, g.xy, 3},
                            {4, 4, g.th},  {g.xy, g.xy, g.th}};
    std::vector<float> ref_e, ref_i, vec_e, vec_i;
    int cases = 0;
    for (const auto& box : boxes)
        for (double density : {1.0, 0.3})
            for (int repeat = 0; repeat < 3; ++repeat) {
                const std::vector<float> in = random_box(rng, g, box[0], box[1], box[2], density);
                convolve_with(pc, Convolution::scalar_full_grid, in, ref_e, ref_i);
                for (Convolution method : kVectorMethods) {
                    convolve_with(pc, method, in, vec_e, vec_i);
                    ASSERT_TRUE(bit_equal(vec_e, ref_e))
                        << "excitation, method " << static_cast<int>(method) << ", box " << box[0] << "x" << box[1]
                        << "x" << box[2] << ", cell " << first_difference(vec_e, ref_e);
                    ASSERT_TRUE(bit_equal(vec_i, ref_i))
                        << "inhibition, method " << static_cast<int>(method) << ", box " << box[0] << "x" << box[1]
                        << "x" << box[2] << ", cell " << first_difference(vec_i, ref_i);
                }
                ++cases;
            }
    EXPECT_EQ(cases, 7 * 2 * 3);
}

// No activity at all: every method gives +0 everywhere.
TEST_P(ConvolutionMethods, EmptyActivityGivesZeros) {
    const Grid g = GetParam();
    PoseCells pc(params_for(g));
    const std::vector<float> in(pc.cell_count(), 0.0f);
    std::vector<float> e, i;
    for (Convolution method : kVectorMethods) {
        convolve_with(pc, method, in, e, i);
        EXPECT_TRUE(bit_equal(e, in));
        EXPECT_TRUE(bit_equal(i, in));
    }
}

// The in-place form attract() uses for excitation (out == in).
TEST_P(ConvolutionMethods, InPlaceEqualsOutOfPlace) {
    const Grid g = GetParam();
    PoseCells pc(params_for(g));
    Rng rng(5);
    const std::vector<float> in = random_box(rng, g, 6, 5, 4, 1.0);
    std::vector<float> ref_e, ref_i;
    convolve_with(pc, Convolution::scalar_full_grid, in, ref_e, ref_i);
    for (Convolution method : kVectorMethods) {
        pc.use_convolution(method);
        std::vector<float> inout = in;
        pc.excite(inout.data(), inout.data());
        EXPECT_TRUE(bit_equal(inout, ref_e)) << static_cast<int>(method);
    }
}

// The whole network: many steps of attractor dynamics, injection and path
// integration give the same activity with every method.
TEST_P(ConvolutionMethods, NetworkRunsIdenticallyWithEveryMethod) {
    const Grid g = GetParam();
    std::vector<float> reference;
    for (Convolution method : {Convolution::scalar_full_grid, Convolution::vector_full_grid,
                               Convolution::vector_active_region}) {
        PoseCells pc(params_for(g));
        pc.use_convolution(method);
        for (int frame = 0; frame < 60; ++frame) {
            if (frame % 7 == 0)
                pc.inject(CellPose{static_cast<float>(frame % g.xy) + 0.3f, 2.6f, static_cast<float>(frame % g.th)}, 0.2f);
            pc.step(3.0, 0.4, 0.1);
        }
        std::vector<float> out(pc.activity(), pc.activity() + pc.cell_count());
        if (reference.empty()) {
            reference = out;
            continue;
        }
        EXPECT_TRUE(bit_equal(out, reference))
            << "method " << static_cast<int>(method) << ", cell " << first_difference(out, reference);
    }
}

INSTANTIATE_TEST_SUITE_P(PoseCells, ConvolutionMethods,
                         ::testing::Values(Grid{30, 36, 7, 5},    // St Lucia
                                           Grid{21, 36, 7, 5},    // defaults
                                           Grid{13, 9, 4, 6},     // even kernels
                                           Grid{10, 9, 9, 3}));  // kernel as wide as an axis

}  // namespace
}  // namespace ratslam
