// Ray-casting camera: forward (pinhole) or panoramic (cylindrical, 360 deg),
// low-resolution 8-bit grey with pixel noise.
#pragma once

#include <cstdint>
#include <vector>

#include "ratslam_sim/world.hpp"

namespace ratslam::sim {

struct Image {
    int width = 0;
    int height = 0;
    std::vector<std::uint8_t> pixels;  // row-major, row 0 at the top

    std::uint8_t at(int x, int y) const {
        return pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                      static_cast<std::size_t>(x)];
    }
};

struct CameraModel {
    int width = 64;
    int height = 48;
    bool panoramic = false;
    // Forward camera: horizontal field of view (rad); square pixels, so the
    // vertical field of view follows from the aspect ratio.
    double hfov = 1.3089969389957472;  // 75 deg
    // Panoramic camera: vertical field of view (rad) of the cylinder.
    double vfov = 0.6981317007977318;  // 40 deg
    double mount_height = 0.3;  // m above the floor
    double pixel_noise = 0.01;  // std of the additive noise (intensity units, 1 = white)
    int supersample = 2;        // samples per pixel along each axis

    static CameraModel forward(int w, int h, double hfov_rad);
    static CameraModel panorama(int w, int h, double vfov_rad);

    // Bearing of the centre of column c relative to the camera heading (rad,
    // CCW positive, so column 0 is the leftmost = largest bearing).
    double column_bearing(double c) const;
    // Column (fractional, pixel centres at i + 0.5) that looks at `bearing`
    // (relative to the heading); for a forward camera it may lie outside the image.
    double bearing_column(double bearing) const;
    // Vertical image coordinate (fractional) of a point at `height` m and
    // horizontal distance `dist` m along the ray of column c.
    double row_of(double c, double dist, double height) const;
};

// Renders the view from pose (x, y, th) under `lighting`. Pixel noise is drawn
// from a generator seeded with `noise_seed` (0 noise std = no draw at all).
Image render(const World& world, const CameraModel& cam, const Lighting& lighting, double x,
             double y, double th, std::uint64_t noise_seed);

}  // namespace ratslam::sim
