// The pose cell network: a 3-D continuous attractor network over (x, y, th),
// wrapping on all three axes, in float32.
#pragma once

#include <cstdint>
#include <vector>

#include "ratslam/params.hpp"

namespace ratslam {

// How the attractor's separable 3-D convolutions are computed. All three give
// bit-identical activity: every cell's sum keeps the reference's terms and
// their order (see pose_cells.cpp).
enum class Convolution {
    scalar_full_grid,      // the reference: one cell at a time, every cell
    vector_full_grid,      // four neighbouring cells per SIMD operation, every cell
    vector_active_region,  // SIMD, only the box around the non-zero cells (default)
};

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
    // W_exc * in and W_inh * in (each cell_count() floats; out may be in), the
    // two convolutions attract() makes, with the configured method. Public for
    // tests and benchmarks.
    void excite(const float* in, float* out) { convolve(excite_kernel_, in, out); }
    void inhibit(const float* in, float* out) { convolve(inhibit_kernel_, in, out); }
    void use_convolution(Convolution method) { method_ = method; }
    Convolution convolution() const { return method_; }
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
    // A run of cells along one axis, start, start + 1, ..., wrapping at the
    // axis length; length 0 is empty.
    struct Span {
        int start = 0, length = 0;
    };
    void convolve(const std::vector<float>& kernel, const float* in, float* out);
    void convolve_scalar(const std::vector<float>& kernel, const float* in, float* out);
    void convolve_vector(const std::vector<float>& kernel, const float* in, float* out, bool whole_grid);
    // The cells of `in` that may be non-zero (every other one is +0), one
    // span per axis.
    struct Box {
        Span x, y, th;
    };
    // Convolves `in`, whose non-zero cells all lie in in_box, and returns the
    // box outside which `out` is +0 (in_box widened by the kernel).
    Box convolve_box(const std::vector<float>& kernel, const float* in, float* out, Box in_box);
    void find_active_box(const float* in, Span& x, Span& y, Span& th);
    void convolve_x(const std::vector<float>& kernel, const float* in, float* out, Span x_out, Span y, Span th);
    void convolve_y(const std::vector<float>& kernel, const float* in, float* out, Span x, Span y_in, Span y_out,
                    Span th);
    void convolve_th(const std::vector<float>& kernel, const float* in, float* out, Span x, Span y, Span th_in,
                     Span th_out);
    void zero_outside(float* out, Span x, Span y, Span th);
    void translate_layers(double cells);
    void rotate_layers(double layers);

    PoseCellParams p_;
    int nxy_, nth_;
    std::vector<float> activity_;
    std::vector<float> tmp_a_, tmp_b_;
    std::vector<float> excite_kernel_, inhibit_kernel_;  // 1-D, normalised, odd or even width
    std::vector<float> layer_cos_, layer_sin_;
    Convolution method_ = Convolution::vector_active_region;
    // Scratch of the vector convolution, sized here: one wrapped line, the
    // kernel's source rows, a row of zeros, which cells hold activity.
    std::vector<float> padded_line_, zero_row_;
    std::vector<const float*> source_rows_;
    std::vector<std::uint8_t> active_x_, active_y_, active_th_;
};

}  // namespace ratslam
