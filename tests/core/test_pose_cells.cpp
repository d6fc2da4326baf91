#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <vector>

#include "ratslam/pose_cells.hpp"

namespace ratslam {
namespace {

constexpr double kPi = 3.14159265358979323846;

PoseCellParams small_params() {
    PoseCellParams p;
    p.pc_dim_xy = 30;
    p.pc_dim_th = 36;
    p.pc_cell_x_size = 0.5;
    return p;
}

// Signed wrapped difference a - b on a circle of n cells.
double wrapped_diff(double a, double b, int n) {
    double d = std::fmod(a - b, n);
    if (d > n / 2.0) d -= n;
    if (d < -n / 2.0) d += n;
    return d;
}

void put_packet(PoseCells& pc, int x, int y, int th) {
    std::fill(pc.activity(), pc.activity() + pc.cell_count(), 0.0f);
    pc.activity()[(static_cast<std::size_t>(th) * pc.dim_xy() + y) * pc.dim_xy() + x] = 1.0f;
}

TEST(PoseCells, StartsWithOneUnitInTheMiddleCell) {
    PoseCells pc(small_params());
    EXPECT_FLOAT_EQ(pc.sum(), 1.0f);
    EXPECT_FLOAT_EQ(pc.at(15, 15, 18), 1.0f);
    const CellPose b = pc.best();
    EXPECT_NEAR(b.x, 15.0, 1e-4);
    EXPECT_NEAR(b.y, 15.0, 1e-4);
    EXPECT_NEAR(b.th, 18.0, 1e-4);
}

// The packet moves vtrans*dt/cell_size cells along its layer's direction, for
// every direction, at slow speed (a fraction of a cell per step) and at fast
// speed (several cells per step, where OpenRatSLAM's weights go negative).
class PathIntegration : public ::testing::TestWithParam<std::tuple<int, double>> {};

TEST_P(PathIntegration, MovesTheExpectedNumberOfCellsWithoutLosingEnergy) {
    const auto [layer, cells_per_step] = GetParam();
    PoseCellParams p = small_params();
    PoseCells pc(p);
    put_packet(pc, 10, 12, layer);
    const double dt = 0.1;
    const double vtrans = cells_per_step * p.pc_cell_x_size / dt;
    const int steps = 7;
    for (int i = 0; i < steps; ++i) pc.path_integrate(vtrans, 0.0, dt);
    const double angle = 2.0 * kPi * layer / p.pc_dim_th;
    const double ex = 10 + steps * cells_per_step * std::cos(angle);
    const double ey = 12 + steps * cells_per_step * std::sin(angle);
    const CellPose b = pc.best();
    EXPECT_NEAR(wrapped_diff(b.x, ex, p.pc_dim_xy), 0.0, 0.05) << "layer " << layer;
    EXPECT_NEAR(wrapped_diff(b.y, ey, p.pc_dim_xy), 0.0, 0.05) << "layer " << layer;
    EXPECT_NEAR(b.th, layer, 1e-3);
    EXPECT_NEAR(pc.sum(), 1.0, 1e-5) << "energy leaked";
    for (std::size_t i = 0; i < pc.cell_count(); ++i) ASSERT_GE(pc.activity()[i], 0.0f);
}

INSTANTIATE_TEST_SUITE_P(EveryDirectionSlowAndFast, PathIntegration,
                         ::testing::Combine(::testing::Values(0, 3, 9, 13, 18, 22, 27, 31),
                                            ::testing::Values(0.3, 1.0, 2.7, 6.4)));

TEST(PoseCells, ReverseMotionMovesBackwards) {
    PoseCellParams p = small_params();
    PoseCells pc(p);
    put_packet(pc, 20, 5, 0);  // heading 0: +x
    pc.path_integrate(-1.5 / 0.1 * p.pc_cell_x_size, 0.0, 0.1);
    EXPECT_NEAR(pc.best().x, 18.5, 0.02);
}

TEST(PoseCells, RotationShiftsLayersBothWays) {
    PoseCellParams p = small_params();
    for (double layers : {0.25, 1.0, 3.5, -0.75, -4.0}) {
        PoseCells pc(p);
        put_packet(pc, 5, 5, 10);
        const double dt = 0.1;
        const double vrot = layers * (2.0 * kPi / p.pc_dim_th) / dt;
        pc.path_integrate(0.0, vrot, dt);
        EXPECT_NEAR(wrapped_diff(pc.best().th, 10 + layers, p.pc_dim_th), 0.0, 0.02) << layers;
        EXPECT_NEAR(pc.best().x, 5.0, 1e-4);
        EXPECT_NEAR(pc.sum(), 1.0, 1e-5);
    }
}

TEST(PoseCells, MotionWrapsAcrossTheEdges) {
    PoseCellParams p = small_params();
    PoseCells pc(p);
    put_packet(pc, 28, 1, 27);  // layer 27 of 36 = 270 degrees: -y
    pc.path_integrate(3.0 / 0.1 * p.pc_cell_x_size, 0.0, 0.1);
    const CellPose b = pc.best();
    EXPECT_NEAR(b.x, 28.0, 0.02);
    EXPECT_NEAR(wrapped_diff(b.y, 28.0, p.pc_dim_xy), 0.0, 0.02);  // 1 - 3 = -2 -> 28
}

TEST(PoseCells, AttractorKeepsAPacketInPlaceAndNormalised) {
    PoseCellParams p = small_params();
    PoseCells pc(p);
    put_packet(pc, 7, 8, 9);
    for (int i = 0; i < 50; ++i) pc.attract();
    EXPECT_NEAR(pc.sum(), 1.0, 1e-5);
    const CellPose b = pc.best();
    EXPECT_NEAR(b.x, 7.0, 1e-3);
    EXPECT_NEAR(b.y, 8.0, 1e-3);
    EXPECT_NEAR(b.th, 9.0, 1e-3);
    // A sustained, compact packet: the peak cell holds a sizeable share and
    // cells far from it hold nothing.
    EXPECT_GT(pc.at(7, 8, 9), 0.01f);
    EXPECT_EQ(pc.at(20, 20, 27), 0.0f);
}

TEST(PoseCells, GlobalInhibitionSilencesWeakActivity) {
    PoseCellParams p = small_params();
    p.pc_global_inhib = 0.001;
    PoseCells pc(p);
    put_packet(pc, 7, 8, 9);
    // A weak second bump far away (smaller than the global inhibition after
    // spreading) must vanish, the strong packet must win.
    pc.activity()[(static_cast<std::size_t>(20) * 30 + 20) * 30 + 20] = 0.01f;
    pc.attract();
    EXPECT_EQ(pc.at(20, 20, 20), 0.0f);
    EXPECT_GT(pc.at(7, 8, 9), 0.0f);
}

// Dense 3-D reference of one attractor update, straight from the definition:
// excitation with exp(-(a^2+b^2+c^2)/(2 var^2)) normalised, inhibition of the
// result with the wider Gaussian, global inhibition, clamp, normalise.
std::vector<double> dense_attract(const std::vector<double>& in, int n, int nth, const PoseCellParams& p) {
    auto kernel = [](int width, double var) {
        std::vector<double> w;
        double total = 0;
        const int c = width / 2;
        for (int a = 0; a < width; ++a)
            for (int b = 0; b < width; ++b)
                for (int t = 0; t < width; ++t) {
                    const double d2 = (a - c) * (a - c) + (b - c) * (b - c) + (t - c) * (t - c);
                    w.push_back(std::exp(-d2 / (2 * var * var)));
                    total += w.back();
                }
        for (double& v : w) v /= total;
        return w;
    };
    auto conv = [&](const std::vector<double>& src, int width, const std::vector<double>& w) {
        std::vector<double> out(src.size(), 0.0);
        const int c = width / 2;
        for (int t = 0; t < nth; ++t)
            for (int y = 0; y < n; ++y)
                for (int x = 0; x < n; ++x) {
                    double acc = 0;
                    int k = 0;
                    for (int a = 0; a < width; ++a)
                        for (int b = 0; b < width; ++b)
                            for (int d = 0; d < width; ++d, ++k) {
                                const int sx = ((x + a - c) % n + n) % n, sy = ((y + b - c) % n + n) % n,
                                          st = ((t + d - c) % nth + nth) % nth;
                                acc += w[static_cast<std::size_t>(k)] * src[static_cast<std::size_t>((st * n + sy) * n + sx)];
                            }
                    out[static_cast<std::size_t>((t * n + y) * n + x)] = acc;
                }
        return out;
    };
    std::vector<double> e = conv(in, p.pc_w_e_dim, kernel(p.pc_w_e_dim, p.pc_w_e_var));
    std::vector<double> i = conv(e, p.pc_w_i_dim, kernel(p.pc_w_i_dim, p.pc_w_i_var));
    double total = 0;
    for (std::size_t k = 0; k < e.size(); ++k) {
        e[k] = std::max(0.0, e[k] - i[k] - p.pc_global_inhib);
        total += e[k];
    }
    for (double& v : e) v /= total;
    return e;
}

TEST(PoseCells, SeparableAttractorEqualsTheDenseDefinition) {
    PoseCellParams p;
    p.pc_dim_xy = 11;
    p.pc_dim_th = 12;
    p.pc_global_inhib = 0.0002;
    PoseCells pc(p);
    // Two bumps, one across the wrap, of unequal height.
    std::fill(pc.activity(), pc.activity() + pc.cell_count(), 0.0f);
    pc.activity()[(static_cast<std::size_t>(0) * 11 + 10) * 11 + 0] = 0.6f;
    pc.activity()[(static_cast<std::size_t>(5) * 11 + 4) * 11 + 6] = 0.4f;
    std::vector<double> ref(pc.activity(), pc.activity() + pc.cell_count());
    for (int step = 0; step < 3; ++step) {
        ref = dense_attract(ref, 11, 12, p);
        pc.attract();
    }
    for (std::size_t k = 0; k < ref.size(); ++k) ASSERT_NEAR(pc.activity()[k], ref[k], 2e-6) << "cell " << k;
}

TEST(PoseCells, SilencedNetworkFallsBackOnItsPeak) {
    // A 1-wide inhibition kernel is the identity: inhibition cancels the
    // excitation exactly and no cell stays active. The network then restarts
    // from its previous peak instead of dividing by zero.
    PoseCellParams p = small_params();
    p.pc_w_i_dim = 1;
    PoseCells pc(p);
    put_packet(pc, 10, 10, 10);
    pc.attract();
    EXPECT_FLOAT_EQ(pc.at(10, 10, 10), 1.0f);
    EXPECT_FLOAT_EQ(pc.sum(), 1.0f);
}

TEST(PoseCells, InjectionAddsEnergyAtAFractionalCell) {
    PoseCells pc(small_params());
    std::fill(pc.activity(), pc.activity() + pc.cell_count(), 0.0f);
    pc.inject(CellPose{3.25f, 4.5f, 35.5f}, 0.2f);
    EXPECT_NEAR(pc.sum(), 0.2, 1e-6);
    const CellPose b = pc.best();
    EXPECT_NEAR(b.x, 3.25, 0.01);
    EXPECT_NEAR(b.y, 4.5, 0.01);
    EXPECT_NEAR(wrapped_diff(b.th, 35.5, 36), 0.0, 0.01);  // across the theta wrap
}

TEST(PoseCells, BestEstimateAveragesAPacketAcrossTheWrap) {
    PoseCells pc(small_params());
    std::fill(pc.activity(), pc.activity() + pc.cell_count(), 0.0f);
    // Equal activity at x = 29 and x = 0: the wrapped mean is 29.5, not 14.5.
    pc.activity()[(static_cast<std::size_t>(5) * 30 + 5) * 30 + 29] = 0.5f;
    pc.activity()[(static_cast<std::size_t>(5) * 30 + 5) * 30 + 0] = 0.5f;
    EXPECT_NEAR(pc.best().x, 29.5, 1e-3);
}

TEST(PoseCells, DistanceWrapsOnEveryAxis) {
    PoseCells pc(small_params());
    EXPECT_NEAR(pc.distance(CellPose{29, 0, 35}, CellPose{1, 28, 1}), std::sqrt(4.0 + 4.0 + 4.0), 1e-5);
    EXPECT_NEAR(pc.distance(CellPose{3, 4, 0}, CellPose{0, 0, 0}), 5.0, 1e-5);
}

TEST(PoseCells, FullStepMovesThePacketAtSpeed) {
    // Attractor dynamics and path integration together: 40 steps of 0.8 cells
    // along layer 9 (90 degrees, +y).
    PoseCellParams p = small_params();
    PoseCells pc(p);
    put_packet(pc, 10, 3, 9);
    for (int i = 0; i < 5; ++i) pc.attract();
    const double dt = 0.1, vtrans = 0.8 * p.pc_cell_x_size / dt;
    for (int i = 0; i < 40; ++i) pc.step(vtrans, 0.0, dt);
    const CellPose b = pc.best();
    EXPECT_NEAR(wrapped_diff(b.y, 3 + 32, 30), 0.0, 0.5);
    EXPECT_NEAR(b.x, 10.0, 0.2);
    EXPECT_NEAR(pc.sum(), 1.0, 1e-4);
}

TEST(PoseCells, RollMovesActivityByWholeCells) {
    PoseCells pc(small_params());
    put_packet(pc, 1, 2, 3);
    pc.roll(-3, 5, 34);
    EXPECT_FLOAT_EQ(pc.at(28, 7, 1), 1.0f);
}

}  // namespace
}  // namespace ratslam
