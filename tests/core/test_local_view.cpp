#include <gtest/gtest.h>

#include <cmath>

#include "ratslam/local_view.hpp"
#include "test_helpers.hpp"

namespace ratslam {
namespace {

using testing::Image;
using testing::random_image;
using testing::shift_columns;

constexpr double kPi = 3.14159265358979323846;

LocalViewParams forward_params(int tx, int ty) {
    LocalViewParams p;
    p.template_x_size = tx;
    p.template_y_size = ty;
    p.vt_shift_match = 4;
    p.vt_step_match = 1;
    p.vt_match_threshold = 0.03;
    p.vt_max_templates = 100;
    return p;
}

void store_current(TemplateStore& store, const LocalView& lv, std::uint32_t seq) {
    TemplateStore::Info info;
    info.mean = lv.current_mean();
    store.add(GlobalId{0, seq}, lv.current(), info);
}

TEST(LocalView, BlockAveragesTheCropAndDropsLeftovers) {
    LocalViewParams p = forward_params(2, 1);
    p.vt_shift_match = 0;
    p.image_crop_x_min = 1;
    p.image_crop_x_max = 6;  // 5 pixels wide -> blocks of 2, one pixel dropped
    p.image_crop_y_min = 1;
    p.image_crop_y_max = -1;
    Image img{7, 3, std::vector<std::uint8_t>(21, 0)};
    // Row 0 (cropped away) is bright; rows 1-2 hold the blocks.
    for (int x = 0; x < 7; ++x) img.at(x, 0) = 255;
    img.at(1, 1) = 100; img.at(2, 1) = 200; img.at(1, 2) = 0;   img.at(2, 2) = 100;  // block 0 mean 100
    img.at(3, 1) = 255; img.at(4, 1) = 255; img.at(3, 2) = 255; img.at(4, 2) = 255;  // block 1 mean 255
    img.at(5, 1) = 0;   img.at(5, 2) = 0;                                            // dropped column
    LocalView lv(p, 7, 3);
    lv.make_template(img.view());
    EXPECT_EQ(lv.current()[0], 100);
    EXPECT_EQ(lv.current()[1], 255);
    EXPECT_NEAR(lv.current_mean(), (100 + 255) / 2.0 / 255.0, 1e-6);
}

TEST(LocalView, GlobalNormalisationScalesToTheTargetMean) {
    LocalViewParams p = forward_params(4, 1);
    p.vt_shift_match = 0;
    p.vt_normalisation = 0.4;
    Image img{4, 1, {25, 50, 75, 100}};  // mean 62.5/255
    LocalView lv(p, 4, 1);
    lv.make_template(img.view());
    EXPECT_NEAR(lv.current_mean(), 0.4, 2.0 / 255.0);
    // Proportions kept: 25:50:75:100.
    EXPECT_NEAR(lv.current()[3] / static_cast<double>(lv.current()[0]), 4.0, 0.05);
}

TEST(LocalView, PatchNormalisationStandardisesNeighbourhoods) {
    LocalViewParams p = forward_params(5, 5);
    p.vt_shift_match = 0;
    p.vt_patch_normalise = 1;
    // A flat image has zero std everywhere: every cell becomes 0.5.
    Image flat{5, 5, std::vector<std::uint8_t>(25, 90)};
    LocalView lv(p, 5, 5);
    lv.make_template(flat.view());
    for (int i = 0; i < 25; ++i) EXPECT_EQ(lv.current()[i], 128) << i;  // round(0.5*255)
    // A bright centre on a dark field: centre well above 0.5, its neighbours below.
    Image dot{5, 5, std::vector<std::uint8_t>(25, 10)};
    dot.at(2, 2) = 250;
    lv.make_template(dot.view());
    EXPECT_GT(lv.current()[12], 200);
    EXPECT_LT(lv.current()[11], 128);
    // Same result for the same image after a brightness gain: normalised.
    Image dot2 = dot;
    for (auto& v : dot2.pixels) v = static_cast<std::uint8_t>(v / 2);
    std::vector<std::uint8_t> first(lv.current(), lv.current() + 25);
    lv.make_template(dot2.view());
    for (int i = 0; i < 25; ++i) EXPECT_NEAR(lv.current()[i], first[static_cast<std::size_t>(i)], 2) << i;
}

TEST(LocalView, ForwardShiftedTemplateIsMatchedAtTheRightShift) {
    const LocalViewParams p = forward_params(40, 6);
    const Image base = random_image(40, 6, 7);
    LocalView lv(p, 40, 6);
    TemplateStore store(10, 40, 6);
    store.add(GlobalId{0, 0}, random_image(40, 6, 99).pixels.data(), TemplateStore::Info{});  // a distractor
    lv.make_template(base.view());
    store_current(store, lv, 1);
    for (int k = -4; k <= 4; ++k) {
        lv.make_template(shift_columns(base, k).view());
        const ViewMatch m = lv.match(store);
        EXPECT_EQ(m.index, 1u) << k;
        EXPECT_EQ(m.shift, k);
        EXPECT_NEAR(m.error, 0.0, 1e-6) << k;
    }
}

TEST(LocalView, PanoramicMatchReturnsTheRelativeHeading) {
    LocalViewParams p = forward_params(60, 4);
    p.vt_panoramic = 1;
    const Image base = random_image(60, 4, 11);
    LocalView lv(p, 60, 4);
    TemplateStore store(10, 60, 4);
    lv.make_template(base.view());
    store_current(store, lv, 0);
    // Turning left by a moves the scene right by a*X/2pi columns.
    for (int k : {0, 1, 5, 15, 29, 30, -7, -25}) {
        lv.make_template(shift_columns(base, k).view());
        const ViewMatch m = lv.match(store);
        ASSERT_EQ(m.index, 0u);
        EXPECT_NEAR(m.error, 0.0, 1e-6);
        double expected = 2.0 * kPi * k / 60.0;
        while (expected > kPi) expected -= 2 * kPi;
        while (expected <= -kPi) expected += 2 * kPi;
        EXPECT_NEAR(m.relative_heading, expected, 1e-5) << k;
    }
}

// forward_turn: the heading between a forward camera's view and the
// template it matched. Templates of 40 x 6 from 12-row images of `width`
// pixels, cropped to [crop_min, crop_max): a column averages two pixels.
class ForwardTurn : public ::testing::Test {
protected:
    explicit ForwardTurn(bool panoramic = false, int width = 80, int crop_min = 0, int crop_max = -1)
        : width_(width), lv_(params(panoramic, crop_min, crop_max), width, 12), store_(4, 40, 6) {
        lv_.make_template(testing::smooth_scene(width_, 12, 0.0).view());
        store_current(store_, lv_, 0);
    }
    static LocalViewParams params(bool panoramic, int crop_min, int crop_max) {
        LocalViewParams p = forward_params(40, 6);
        p.vt_panoramic = panoramic ? 1 : 0;
        p.image_crop_x_min = crop_min;
        p.image_crop_x_max = crop_max;
        return p;
    }
    // The scene turned `shift_px` pixels right: its match and turn, camera_fov_deg 80.
    double turn(double shift_px, ViewMatch* match = nullptr) {
        lv_.make_template(testing::smooth_scene(width_, 12, shift_px).view());
        const ViewMatch m = lv_.match(store_);
        if (match != nullptr) *match = m;
        return lv_.forward_turn(lv_.current(), store_.pixels(0), m, 80.0);
    }
    int width_;
    LocalView lv_;
    TemplateStore store_;
};

constexpr double kDeg = kPi / 180.0;

TEST_F(ForwardTurn, IsTheMatchsShiftTimesTheAngleAColumnSpans) {
    // 80 degrees across 80 pixels: a column of two pixels spans 2 degrees.
    for (int k = -4; k <= 4; ++k) {
        ViewMatch m;
        const double t = turn(2.0 * k, &m);
        ASSERT_EQ(m.index, 0u);
        EXPECT_EQ(m.shift, k);
        EXPECT_NEAR(t, 2.0 * k * kDeg, 0.25 * 2.0 * kDeg) << k;
    }
    EXPECT_EQ(lv_.forward_turn(lv_.current(), store_.pixels(0), ViewMatch{}, 80.0), 0.0);  // no match
}

TEST_F(ForwardTurn, AViewTurnedBetweenColumnsIsPlacedBetweenThem) {
    // One pixel is half a column: the shift alone says 0 or 2 degrees.
    for (double px : {1.0, -1.0, 3.0, 0.5}) EXPECT_NEAR(turn(px), px * kDeg, 0.25 * 2.0 * kDeg) << px;
}

class CroppedForwardTurn : public ForwardTurn {
protected:
    CroppedForwardTurn() : ForwardTurn(false, 120, 20, 100) {}
};

TEST_F(CroppedForwardTurn, AColumnSpansItsPixelsShareOfTheFieldOfView) {
    // 80 degrees across 120 pixels; a column averages two of the crop's 80
    // (x 20 to 100): 4/3 degrees.
    for (int k : {-3, 2}) {
        ViewMatch m;
        const double t = turn(2.0 * k, &m);
        ASSERT_EQ(m.shift, k);
        EXPECT_NEAR(t, k * 4.0 / 3.0 * kDeg, 0.25 * kDeg) << k;
    }
}

class PanoramicForwardTurn : public ForwardTurn {
protected:
    PanoramicForwardTurn() : ForwardTurn(true) {}
};

TEST_F(PanoramicForwardTurn, IsZeroTheMatchReportsItsRelativeHeading) {
    ViewMatch m;
    EXPECT_EQ(turn(6.0, &m), 0.0);
    EXPECT_NEAR(m.relative_heading, 3.0 * 9.0 * kDeg, 1e-5);  // 40 columns round: 9 degrees each
}

TEST(LocalView, ErrorIsTheMeanAbsoluteDifference) {
    LocalViewParams p = forward_params(10, 1);
    p.vt_shift_match = 0;
    LocalView lv(p, 10, 1);
    TemplateStore store(4, 10, 1);
    Image a{10, 1, std::vector<std::uint8_t>(10, 100)};
    lv.make_template(a.view());
    store_current(store, lv, 0);
    Image b = a;
    b.at(3, 0) = 151;  // one cell off by 51 of 10 -> MAD = 51/255/10 = 0.02
    lv.make_template(b.view());
    const ViewMatch m = lv.match(store);
    EXPECT_NEAR(m.error, 0.02, 1e-6);
}

TEST(LocalView, MeanFilterSkipsTemplatesOfAnotherBrightness) {
    LocalViewParams p = forward_params(10, 1);
    p.vt_shift_match = 0;
    p.vt_match_threshold = 0.03;
    LocalView lv(p, 10, 1);
    TemplateStore store(4, 10, 1);
    Image dark{10, 1, std::vector<std::uint8_t>(10, 50)};
    lv.make_template(dark.view());
    store_current(store, lv, 0);
    Image bright{10, 1, std::vector<std::uint8_t>(10, 200)};
    lv.make_template(bright.view());
    EXPECT_EQ(lv.match(store).index, kNone);
}

TEST(LocalView, EarlyExitFindsTheSameBestAsAnExhaustiveSearch) {
    for (int panoramic = 0; panoramic <= 1; ++panoramic) {
        LocalViewParams p = forward_params(24, 5);
        p.vt_panoramic = panoramic;
        p.vt_match_threshold = 1.0;  // mean filter off in effect
        LocalView lv(p, 24, 5);
        TemplateStore store(200, 24, 5);
        for (std::uint32_t i = 0; i < 200; ++i) {
            lv.make_template(random_image(24, 5, 1000 + i, 60, 200).view());
            store_current(store, lv, i);
        }
        for (int q = 0; q < 20; ++q) {
            lv.make_template(random_image(24, 5, 5000 + static_cast<std::uint64_t>(q), 60, 200).view());
            const ViewMatch m = lv.match(store);
            float best = 2.0f;
            std::uint32_t best_index = kNone;
            const int offsets = panoramic ? 24 : 9;
            for (std::uint32_t t = 0; t < store.size(); ++t)
                for (int o = 0; o < offsets; ++o) {
                    const float d = lv.difference(lv.current(), store.pixels(t), o);
                    if (d < best) {
                        best = d;
                        best_index = t;
                    }
                }
            EXPECT_EQ(m.index, best_index);
            EXPECT_FLOAT_EQ(m.error, best);
        }
    }
}

TEST(LocalView, MatchOthersSkipsTheGivenRobotsTemplatesInOneThreadOrSeveral) {
    for (int threads : {1, 2}) {
        LocalViewParams p = forward_params(24, 5);
        p.vt_match_threshold = 1.0;
        LocalView lv(p, 24, 5);
        lv.set_match_threads(threads);
        TemplateStore store(64, 24, 5);
        const Image scene = random_image(24, 5, 77, 60, 200);
        // Robot 0 learned the scene exactly, robot 1 under noise, robot 2 a
        // little more noise; other scenes besides.
        for (std::uint32_t i = 0; i < 40; ++i) {
            lv.make_template(random_image(24, 5, 2000 + i, 60, 200).view());
            TemplateStore::Info info;
            info.mean = lv.current_mean();
            store.add(GlobalId{static_cast<std::uint16_t>(i % 3), 100 + i}, lv.current(), info);
        }
        const int noise[3] = {0, 6, 12};
        std::uint32_t learned[3];
        for (std::uint16_t robot = 0; robot < 3; ++robot) {
            lv.make_template(testing::add_noise(scene, 9 + robot, noise[robot]).view());
            TemplateStore::Info info;
            info.mean = lv.current_mean();
            learned[robot] = store.add(GlobalId{robot, robot}, lv.current(), info);
        }
        lv.make_template(scene.view());
        EXPECT_EQ(lv.match(store).index, learned[0]) << threads;
        const ViewMatch others = lv.match_others(store, 0);
        EXPECT_EQ(others.index, learned[1]) << threads;
        EXPECT_FLOAT_EQ(others.error, lv.error_against(store, learned[1])) << threads;
        EXPECT_EQ(lv.match_others(store, 1).index, learned[0]) << threads;
        // A store of one robot's templates alone has none of another's.
        TemplateStore own(4, 24, 5);
        TemplateStore::Info info;
        info.mean = lv.current_mean();
        own.add(GlobalId{0, 0}, lv.current(), info);
        EXPECT_EQ(lv.match_others(own, 0).index, kNone) << threads;
        EXPECT_EQ(lv.match_others(own, 1).index, 0u) << threads;
    }
}

TEST(TemplateStore, RefusesTemplatesWhenFull) {
    TemplateStore store(2, 3, 1);
    const std::uint8_t px[3] = {1, 2, 3};
    EXPECT_EQ(store.add(GlobalId{1, 0}, px, {}), 0u);
    EXPECT_EQ(store.add(GlobalId{1, 1}, px, {}), 1u);
    EXPECT_TRUE(store.full());
    EXPECT_EQ(store.add(GlobalId{1, 2}, px, {}), kNone);
    EXPECT_EQ(store.size(), 2u);
    EXPECT_EQ(store.find(GlobalId{1, 1}), 1u);
    EXPECT_EQ(store.pixels(1)[2], 3);
}

}  // namespace
}  // namespace ratslam
