// The pose cell network: a 3-D continuous attractor network over (x, y, th),
// wrapping on all three axes, in float32.
#pragma once

#include <cstdint>
#include <vector>

#include "ratslam/params.hpp"

namespace ratslam {

struct CellPose {
    float x = 0.0f, y = 0.0f, th = 0.0f;  // in cells, each in [0, dim)
};

class PoseCells {
public:
    explicit PoseCells(const PoseCellParams& params);

    int dim_xy() const { return nxy_; }
    int dim_th() const { return nth_; }
    std::size_t cell_count() const { return activity_.size(); }
    // Activity, layout [th][y][x] (x fastest).
    const float* activity() const { return activity_.data(); }
    float* activity() { return activity_.data(); }
    float at(int x, int y, int th) const { return activity_[index(x, y, th)]; }

    // One unit of activity in the middle cell (OpenRatSLAM's start state).
    void reset();
    // Adds energy at a fractional cell position, spread trilinearly over the
    // eight surrounding cells (wrapped), so the sum added equals `energy`.
    void inject(CellPose where, float energy);
    // Attractor dynamics then path integration (vtrans m/s, vrot rad/s, dt s).
    void step(double vtrans, double vrot, double dt);
    // The attractor dynamics alone: excitation, inhibition, global
    // inhibition, normalisation.
    void attract();
    // Path integration alone: every theta layer shifted along its direction by
    // vtrans*dt/pc_cell_x_size cells, then the layers rotated by
    // vrot*dt/(2pi/dim_th); linear interpolation, any distance, no energy lost.
    void path_integrate(double vtrans, double vrot, double dt);
    // Moves the whole activity by whole cells (used by map merging, f).
    void roll(int dx, int dy, int dth);

    // Best estimate: the argmax cell, then the wrapped (circular) weighted
    // mean of the activity in the 7x7x7 box around it, per axis.
    CellPose best() const;
    // Wrapped distance in cells between two cell poses (x, y and theta).
    float distance(CellPose a, CellPose b) const;
    float sum() const;

private:
    std::size_t index(int x, int y, int th) const {
        return (static_cast<std::size_t>(th) * static_cast<std::size_t>(nxy_) + static_cast<std::size_t>(y)) *
                   static_cast<std::size_t>(nxy_) +
               static_cast<std::size_t>(x);
    }
    void convolve(const std::vector<float>& kernel, const float* in, float* out);
    void translate_layers(double cells);
    void rotate_layers(double layers);

    PoseCellParams p_;
    int nxy_, nth_;
    std::vector<float> activity_;
    std::vector<float> tmp_a_, tmp_b_;
    std::vector<float> excite_kernel_, inhibit_kernel_;  // 1-D, normalised, odd or even width
    std::vector<float> layer_cos_, layer_sin_;
};

}  // namespace ratslam
