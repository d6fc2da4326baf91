// A synthetic world for engine tests: N places evenly spaced on a circle, each
// with its own random view; a robot drives the circle anticlockwise, one place
// per frame, seeing the place's view with a little pixel noise.
#pragma once

#include <cmath>
#include <vector>

#include "ratslam/engine.hpp"
#include "test_helpers.hpp"

namespace ratslam::testing {

struct LoopWorld {
    int places = 50;
    double radius = 4.0;
    double dt = 0.1;
    int width = 32, height = 8;
    double odo_scale = 1.0;  // wheel odometry reads vtrans * scale
    double vrot_bias = 0.0;  // rad/s added to vrot
    std::vector<Image> views;

    LoopWorld() { make_views(); }
    void make_views() {
        views.clear();
        for (int k = 0; k < places; ++k) views.push_back(random_image(width, height, 1000 + static_cast<std::uint64_t>(k)));
    }
    double step_length() const { return 2.0 * 3.14159265358979323846 * radius / places; }
    double vtrans() const { return step_length() / dt; }
    double vrot() const { return 2.0 * 3.14159265358979323846 / places / dt; }
    Odometry odometry() const { return Odometry{vtrans() * odo_scale, vrot() + vrot_bias}; }
    Image frame(int i) const { return add_noise(views[static_cast<std::size_t>(i % places)], 77 + static_cast<std::uint64_t>(i), 3); }
    // True position of the robot at frame i (starts at angle 0 facing +y... as
    // a robot driving anticlockwise around the origin).
    void truth(int i, double& x, double& y) const {
        const double a = 2.0 * 3.14159265358979323846 * i / places;
        x = radius * std::sin(a);
        y = radius * (1.0 - std::cos(a));
    }

    static Params params() {
        Params p;
        p.lv.template_x_size = 32;
        p.lv.template_y_size = 8;
        p.lv.vt_shift_match = 2;
        p.lv.vt_step_match = 1;
        p.lv.vt_match_threshold = 0.05;
        p.lv.vt_max_templates = 500;
        p.pc.pc_dim_xy = 30;
        p.pc.pc_cell_x_size = 1.0;
        p.pc.exp_delta_pc_threshold = 2.0;
        p.em.exp_initial_em_deg = 0.0;
        p.em.exp_loops = 20;
        p.em.exp_max_experiences = 1000;
        p.em.exp_max_links = 2000;
        return p;
    }
};

}  // namespace ratslam::testing
