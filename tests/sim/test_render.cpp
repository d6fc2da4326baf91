#include <gtest/gtest.h>

#include <time.h>

#include <cmath>

#include "ratslam_sim/camera.hpp"
#include "ratslam_sim/scenarios.hpp"
#include "ratslam_sim/world.hpp"

using namespace ratslam::sim;

namespace {

constexpr double kPi = 3.141592653589793;

// A black world (no ceiling, black floor and sky) to put test walls into.
World black_world() {
    World w;
    w.has_ceiling = false;
    w.ceiling_shade = 0.0;
    w.floor_shade = 0.0;
    return w;
}

int flat(World& w, double shade) {
    Texture t;
    t.kind = Texture::Kind::Uniform;
    t.base = shade;
    t.contrast = 0.0;
    return w.add_texture(t);
}

Lighting neutral() {
    Lighting l;
    l.directional = 0.0;
    return l;
}

CameraModel exact_forward() {
    CameraModel c = CameraModel::forward(64, 48, kPi / 2);  // f = 32 px
    c.mount_height = 0.5;
    c.pixel_noise = 0.0;
    c.supersample = 1;
    return c;
}

}  // namespace

// Wall 2 m ahead, 1.5 m high, camera 0.5 m high, f = 32: the top edge is at
// row 24 - (1.0 / 2) * 32 = 8 and the foot at row 24 + (0.5 / 2) * 32 = 32 in every column.
TEST(Render, WallAtKnownDistanceFillsExpectedRows) {
    World w = black_world();
    const int white = flat(w, 1.0);
    w.segments.push_back({{2.0, -20.0}, {2.0, 20.0}, 0.0, 1.5, white, 0.0});
    const CameraModel cam = exact_forward();
    const Image img = render(w, cam, neutral(), 0.0, 0.0, 0.0, 1);
    ASSERT_EQ(img.width, 64);
    ASSERT_EQ(img.height, 48);
    for (int x = 0; x < 64; ++x)
        for (int y = 0; y < 48; ++y) {
            const bool wall = y >= 8 && y < 32;
            ASSERT_EQ(img.at(x, y), wall ? 255 : 0) << "x=" << x << " y=" << y;
        }
    EXPECT_NEAR(cam.row_of(0.5 * 64, 2.0, 1.5), 8.0, 1e-12);
    EXPECT_NEAR(cam.row_of(0.5 * 64, 2.0, 0.0), 32.0, 1e-12);
}

// Wall 1 m further: top edge at 24 - (1.0 / 3) * 32 = 13.33, so rows from 13 (centre 13.5);
// foot at 24 + (0.5 / 3) * 32 = 29.33, so rows up to 28.
TEST(Render, FartherWallLooksSmaller) {
    World w = black_world();
    const int white = flat(w, 1.0);
    w.segments.push_back({{3.0, -20.0}, {3.0, 20.0}, 0.0, 1.5, white, 0.0});
    const Image img = render(w, exact_forward(), neutral(), 0.0, 0.0, 0.0, 1);
    for (int y = 0; y < 48; ++y) EXPECT_EQ(img.at(32, y), (y >= 13 && y < 29) ? 255 : 0) << y;
}

// A white panel y in [-0.5, 0.5] on a grey wall 3 m ahead spans bearings
// +-atan(1/6), i.e. columns 32 -+ 32/6 -> pixel centres 27.5 .. 36.5; a panel at
// y in [1, 2] (to the left) spans columns 32 - 64/3 .. 32 - 32/3 -> 11 .. 20.
TEST(Render, UniqueWallPanelAppearsInExpectedColumns) {
    World w = black_world();
    const int grey = flat(w, 0.5);
    const int white = flat(w, 1.0);
    w.segments.push_back({{3.0, -10.0}, {3.0, -0.5}, 0.0, 2.0, grey, 0.0});
    w.segments.push_back({{3.0, -0.5}, {3.0, 0.5}, 0.0, 2.0, white, 0.0});
    w.segments.push_back({{3.0, 0.5}, {3.0, 1.0}, 0.0, 2.0, grey, 0.0});
    w.segments.push_back({{3.0, 1.0}, {3.0, 2.0}, 0.0, 2.0, white, 0.0});
    w.segments.push_back({{3.0, 2.0}, {3.0, 10.0}, 0.0, 2.0, grey, 0.0});
    const CameraModel cam = exact_forward();
    const Image img = render(w, cam, neutral(), 0.0, 0.0, 0.0, 1);
    for (int x = 0; x < 64; ++x) {
        const bool white_col = (x >= 27 && x <= 36) || (x >= 11 && x <= 20);
        EXPECT_EQ(img.at(x, 24), white_col ? 255 : 128) << "x=" << x;
    }
    // Turning the camera left by 0.3 rad moves the centre panel to the right, to
    // the columns whose bearing (relative) falls in [-atan(1/6) - 0.3, atan(1/6) - 0.3].
    const double th = 0.3;
    const Image turned = render(w, cam, neutral(), 0.0, 0.0, th, 1);
    int count = 0;
    for (int x = 0; x < 64; ++x) {
        const double b = cam.column_bearing(x + 0.5) + th;  // world bearing of the column
        const double yhit = 3.0 * std::tan(b);
        const bool white_col = (yhit > -0.5 && yhit < 0.5) || (yhit > 1.0 && yhit < 2.0);
        if (yhit > -0.5 && yhit < 0.5) ++count;
        EXPECT_EQ(turned.at(x, 24), white_col ? 255 : 128) << "x=" << x;
    }
    EXPECT_GT(count, 5);
    EXPECT_GT(cam.bearing_column(std::atan(1.0 / 6.0) - th), 32.0);
}

// Panoramic 120 columns = 3 deg each, centre column 60 = straight ahead, bearings
// growing to the left. A 0.4 m wide white post 2 m to the left (bearing +90 deg,
// half-width atan(0.1) = 5.71 deg) covers columns whose centres lie within 5.71 deg
// of 90: 28..31 (bearings 94.5 .. 85.5).
TEST(Render, PanoramicColumnForKnownBearing) {
    World w = black_world();
    const int white = flat(w, 1.0);
    w.segments.push_back({{-0.2, 2.0}, {0.2, 2.0}, 0.0, 2.0, white, 0.0});
    CameraModel cam = CameraModel::panorama(120, 24, 40.0 * kPi / 180.0);
    cam.pixel_noise = 0.0;
    cam.supersample = 1;
    const Image img = render(w, cam, neutral(), 0.0, 0.0, 0.0, 1);
    for (int x = 0; x < 120; ++x) EXPECT_EQ(img.at(x, 12), (x >= 28 && x <= 31) ? 255 : 0) << "x=" << x;
    EXPECT_NEAR(cam.bearing_column(kPi / 2), 30.0, 1e-9);
    EXPECT_NEAR(cam.column_bearing(60.0), 0.0, 1e-12);
    // Facing north the post is straight ahead: columns 58..61.
    const Image north = render(w, cam, neutral(), 0.0, 0.0, kPi / 2, 1);
    for (int x = 0; x < 120; ++x) EXPECT_EQ(north.at(x, 12), (x >= 58 && x <= 61) ? 255 : 0) << "x=" << x;
    // Behind (bearing 180 deg) wraps to the image edges.
    const Image south = render(w, cam, neutral(), 0.0, 0.0, -kPi / 2, 1);
    EXPECT_EQ(south.at(0, 12), 255);
    EXPECT_EQ(south.at(119, 12), 255);
    EXPECT_EQ(south.at(60, 12), 0);
}

// A low box hides the lower part of the far wall only: above its top the far
// wall shows, below the box's top the box does.
TEST(Render, LowObstacleOccludesOnlyBelowItsTop) {
    World w = black_world();
    const int white = flat(w, 1.0);
    const int grey = flat(w, 0.5);
    w.segments.push_back({{4.0, -20.0}, {4.0, 20.0}, 0.0, 3.0, white, 0.0});
    w.segments.push_back({{2.0, -20.0}, {2.0, 20.0}, 0.0, 0.5, grey, 0.0});  // top at camera height
    const Image img = render(w, exact_forward(), neutral(), 0.0, 0.0, 0.0, 1);
    // Rows above the horizon see the far wall, rows below the near box (foot at row 32).
    EXPECT_EQ(img.at(32, 10), 255);
    EXPECT_EQ(img.at(32, 23), 255);
    EXPECT_EQ(img.at(32, 24), 128);
    EXPECT_EQ(img.at(32, 31), 128);
    EXPECT_EQ(img.at(32, 40), 0);
}

TEST(Render, FloorAndCeilingAreDistinctShades) {
    World w;
    w.floor_shade = 0.2;
    w.ceiling_shade = 0.9;
    w.ceiling_height = 2.0;
    const Image img = render(w, exact_forward(), neutral(), 0.0, 0.0, 0.0, 1);
    EXPECT_EQ(img.at(10, 47), static_cast<int>(std::floor(0.2 * 255 + 0.5)));
    EXPECT_EQ(img.at(10, 0), static_cast<int>(std::floor(0.9 * 255 + 0.5)));
}

TEST(Render, PixelNoiseIsSeededAndHasConfiguredStd) {
    World w = black_world();
    const int grey = flat(w, 0.5);
    w.segments.push_back({{0.5, -20.0}, {0.5, 20.0}, 0.0, 5.0, grey, 0.0});  // fills the view
    CameraModel cam = exact_forward();
    cam.pixel_noise = 0.02;
    const Image a = render(w, cam, neutral(), 0.0, 0.0, 0.0, 11);
    const Image b = render(w, cam, neutral(), 0.0, 0.0, 0.0, 11);
    const Image c = render(w, cam, neutral(), 0.0, 0.0, 0.0, 12);
    EXPECT_EQ(a.pixels, b.pixels);
    EXPECT_NE(a.pixels, c.pixels);
    double sum = 0, sum2 = 0;
    for (auto p : a.pixels) {
        sum += p;
        sum2 += static_cast<double>(p) * p;
    }
    const double n = static_cast<double>(a.pixels.size());
    const double mean = sum / n;
    const double sd = std::sqrt(sum2 / n - mean * mean);
    EXPECT_NEAR(mean, 127.5, 1.0);
    EXPECT_NEAR(sd, 0.02 * 255, 0.1 * 0.02 * 255);
}

TEST(Render, LightingGainChangesBrightness) {
    World w = black_world();
    const int grey = flat(w, 0.5);
    w.segments.push_back({{0.5, -20.0}, {0.5, 20.0}, 0.0, 5.0, grey, 0.0});  // fills the view
    Lighting l = neutral();
    l.gain = 1.2;
    l.offset = 0.05;
    const Image img = render(w, exact_forward(), l, 0.0, 0.0, 0.0, 1);
    EXPECT_EQ(img.at(32, 24), static_cast<int>(std::floor((0.5 * 1.2 + 0.05) * 255 + 0.5)));
    const Lighting r1 = Lighting::random(1, 1.0);
    const Lighting r2 = Lighting::random(2, 1.0);
    EXPECT_NE(r1.gain, r2.gain);
}

