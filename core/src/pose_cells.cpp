#include "ratslam/pose_cells.hpp"

#include <algorithm>
#include <cmath>

#include "ratslam/angles.hpp"

#if defined(__ARM_NEON) || defined(__ARM_NEON__)
#include <arm_neon.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace ratslam {

namespace {

// Half-size of the box averaged around the peak for the best estimate
// (OpenRatSLAM's PC_CELLS_TO_AVG): a 7x7x7 box.
constexpr int kBestBoxHalf = 3;

// 1-D Gaussian exp(-d^2 / (2 var^2)) over offsets -c..w-1-c, normalised to a
// sum of 1, so the separable 3-D kernel sums to 1 (OpenRatSLAM uses the
// configured "var" as the standard deviation).
std::vector<float> gaussian_kernel(int width, double sigma) {
    std::vector<double> w(static_cast<std::size_t>(width));
    const int centre = width / 2;
    double total = 0.0;
    for (int k = 0; k < width; ++k) {
        const double d = static_cast<double>(k - centre);
        w[static_cast<std::size_t>(k)] = std::exp(-(d * d) / (2.0 * sigma * sigma));
        total += w[static_cast<std::size_t>(k)];
    }
    std::vector<float> out(static_cast<std::size_t>(width));
    for (int k = 0; k < width; ++k)
        out[static_cast<std::size_t>(k)] = static_cast<float>(w[static_cast<std::size_t>(k)] / total);
    return out;
}

int wrap(long v, int n) {
    long r = v % n;
    if (r < 0) r += n;
    return static_cast<int>(r);
}

float wrap_cells(double v, int n) {
    double r = std::fmod(v, static_cast<double>(n));
    if (r < 0.0) r += n;
    if (r >= n) r -= n;
    return static_cast<float>(r);
}

// One circular 1-D convolution pass along an axis of length n with the given
// stride between neighbours; `lines` independent lines start at line_start(i).
template <typename LineStart>
void convolve_axis(const std::vector<float>& kernel, const float* in, float* out, int n, std::size_t stride,
                   std::size_t lines, LineStart line_start) {
    const int width = static_cast<int>(kernel.size());
    const int centre = width / 2;
    for (std::size_t line = 0; line < lines; ++line) {
        const std::size_t base = line_start(line);
        for (int i = 0; i < n; ++i) {
            float acc = 0.0f;
            for (int k = 0; k < width; ++k) {
                int src = i + k - centre;
                if (src < 0) src += n;
                if (src >= n) src -= n;
                acc += kernel[static_cast<std::size_t>(k)] * in[base + static_cast<std::size_t>(src) * stride];
            }
            out[base + static_cast<std::size_t>(i) * stride] = acc;
        }
    }
}


// Four float lanes: NEON on ARM, SSE on x86-64, four plain floats elsewhere.
// Only separate multiplies and adds (never a fused multiply-add), so each lane
// rounds exactly as the scalar code does. 32-bit NEON (armhf) flushes
// subnormal numbers (below 1.2e-38) to zero where the scalar VFP code keeps
// them: there the grids are equal only while no cell or product is that
// small. Attract leaves no positive cell below about 1e-12 (a difference of
// numbers near pc_global_inhib), so that takes several path-integration and
// kernel weights at the extremes of their range at once; the equality tests
// run under qemu-arm, which flushes as the hardware does.
#if defined(__ARM_NEON) || defined(__ARM_NEON__)
using Float4 = float32x4_t;
inline Float4 load4(const float* p) { return vld1q_f32(p); }
inline void store4(float* p, Float4 v) { vst1q_f32(p, v); }
inline Float4 splat4(float v) { return vdupq_n_f32(v); }
inline Float4 mul4(Float4 a, Float4 b) { return vmulq_f32(a, b); }
inline Float4 add4(Float4 a, Float4 b) { return vaddq_f32(a, b); }
#elif defined(__SSE2__)
using Float4 = __m128;
inline Float4 load4(const float* p) { return _mm_loadu_ps(p); }
inline void store4(float* p, Float4 v) { _mm_storeu_ps(p, v); }
inline Float4 splat4(float v) { return _mm_set1_ps(v); }
inline Float4 mul4(Float4 a, Float4 b) { return _mm_mul_ps(a, b); }
inline Float4 add4(Float4 a, Float4 b) { return _mm_add_ps(a, b); }
#else
struct Float4 {
    float v[4];
};
inline Float4 load4(const float* p) { return Float4{{p[0], p[1], p[2], p[3]}}; }
inline void store4(float* p, Float4 a) { std::copy(a.v, a.v + 4, p); }
inline Float4 splat4(float v) { return Float4{{v, v, v, v}}; }
inline Float4 mul4(Float4 a, Float4 b) { return Float4{{a.v[0] * b.v[0], a.v[1] * b.v[1], a.v[2] * b.v[2], a.v[3] * b.v[3]}}; }
inline Float4 add4(Float4 a, Float4 b) { return Float4{{a.v[0] + b.v[0], a.v[1] + b.v[1], a.v[2] + b.v[2], a.v[3] + b.v[3]}}; }
#endif

// dst[j] = sum over k = 0..width-1, in that order, of kernel[k] * rows[k][first + j],
// for j in [0, count): the reference's sum for each cell, four cells at a time.
void weighted_sum_run(const float* kernel, int width, const float* const* rows, int first, float* dst, int count) {
    int j = 0;
    for (; j + 4 <= count; j += 4) {
        Float4 acc = splat4(0.0f);
        for (int k = 0; k < width; ++k) acc = add4(acc, mul4(splat4(kernel[k]), load4(rows[k] + first + j)));
        store4(dst + j, acc);
    }
    for (; j < count; ++j) {
        float acc = 0.0f;
        for (int k = 0; k < width; ++k) acc += kernel[k] * rows[k][first + j];
        dst[j] = acc;
    }
}

// Calls run(begin, count) for the one or two contiguous pieces of a span.
template <typename Run>
void for_each_run(int start, int length, int n, Run run) {
    const int first = std::min(length, n - start);
    if (first > 0) run(start, first);
    if (length > first) run(0, length - first);
}

}  // namespace

PoseCells::PoseCells(const PoseCellParams& params)
    : p_(params),
      nxy_(params.pc_dim_xy),
      nth_(params.pc_dim_th),
      activity_(static_cast<std::size_t>(nxy_) * static_cast<std::size_t>(nxy_) * static_cast<std::size_t>(nth_)),
      tmp_a_(activity_.size()),
      tmp_b_(activity_.size()),
      excite_kernel_(gaussian_kernel(params.pc_w_e_dim, params.pc_w_e_var)),
      inhibit_kernel_(gaussian_kernel(params.pc_w_i_dim, params.pc_w_i_var)),
      layer_cos_(static_cast<std::size_t>(nth_)),
      layer_sin_(static_cast<std::size_t>(nth_)),
      padded_line_(static_cast<std::size_t>(std::max(nxy_, nth_) + std::max(params.pc_w_e_dim, params.pc_w_i_dim))),
      zero_row_(static_cast<std::size_t>(nxy_), 0.0f),
      source_rows_(static_cast<std::size_t>(std::max(params.pc_w_e_dim, params.pc_w_i_dim))),
      active_x_(static_cast<std::size_t>(nxy_)),
      active_y_(static_cast<std::size_t>(nxy_)),
      active_th_(static_cast<std::size_t>(nth_)) {
    for (int th = 0; th < nth_; ++th) {
        const double angle = kTwoPi * th / nth_;
        layer_cos_[static_cast<std::size_t>(th)] = static_cast<float>(std::cos(angle));
        layer_sin_[static_cast<std::size_t>(th)] = static_cast<float>(std::sin(angle));
    }
    reset();
}

void PoseCells::reset() {
    std::fill(activity_.begin(), activity_.end(), 0.0f);
    activity_[index(nxy_ / 2, nxy_ / 2, nth_ / 2)] = 1.0f;
}

void PoseCells::inject(CellPose where, float energy) {
    const double fx = std::floor(where.x), fy = std::floor(where.y), ft = std::floor(where.th);
    const float ax = static_cast<float>(where.x - fx), ay = static_cast<float>(where.y - fy),
                at = static_cast<float>(where.th - ft);
    const int x0 = wrap(static_cast<long>(fx), nxy_), y0 = wrap(static_cast<long>(fy), nxy_),
              t0 = wrap(static_cast<long>(ft), nth_);
    const int x1 = (x0 + 1) % nxy_, y1 = (y0 + 1) % nxy_, t1 = (t0 + 1) % nth_;
    const float wx[2] = {1.0f - ax, ax}, wy[2] = {1.0f - ay, ay}, wt[2] = {1.0f - at, at};
    const int xs[2] = {x0, x1}, ys[2] = {y0, y1}, ts[2] = {t0, t1};
    for (int k = 0; k < 2; ++k)
        for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 2; ++i) activity_[index(xs[i], ys[j], ts[k])] += energy * wx[i] * wy[j] * wt[k];
}

void PoseCells::convolve(const std::vector<float>& kernel, const float* in, float* out) {
    switch (method_) {
        case Convolution::scalar_full_grid: convolve_scalar(kernel, in, out); return;
        case Convolution::vector_full_grid: convolve_vector(kernel, in, out, true); return;
        case Convolution::vector_active_region: convolve_vector(kernel, in, out, false); return;
    }
}

void PoseCells::convolve_scalar(const std::vector<float>& kernel, const float* in, float* out) {
    const std::size_t nx = static_cast<std::size_t>(nxy_), nt = static_cast<std::size_t>(nth_);
    // Along x (contiguous), then y, then theta; in -> a -> b -> out.
    convolve_axis(kernel, in, tmp_a_.data(), nxy_, 1, nx * nt, [&](std::size_t line) { return line * nx; });
    convolve_axis(kernel, tmp_a_.data(), tmp_b_.data(), nxy_, nx, nx * nt,
                  [&](std::size_t line) { return (line / nx) * nx * nx + (line % nx); });
    convolve_axis(kernel, tmp_b_.data(), out, nth_, nx * nx, nx * nx, [](std::size_t line) { return line; });
}

namespace {

bool span_contains(int start, int length, int v, int n) { return wrap(static_cast<long>(v) - start, n) < length; }

// The shortest span holding every flagged cell of a circular axis: all of it
// but its longest circular run of unflagged cells.
void covering_span(const std::uint8_t* flagged, int n, int& start, int& length) {
    int first = -1;
    for (int i = 0; i < n && first < 0; ++i)
        if (flagged[i]) first = i;
    if (first < 0) {
        start = 0;
        length = 0;
        return;
    }
    int longest_gap = 0, gap = 0, after_longest = first;
    for (int step = 1; step <= n; ++step) {
        const int i = (first + step) % n;
        if (!flagged[i]) {
            ++gap;
            continue;
        }
        if (gap > longest_gap) {
            longest_gap = gap;
            after_longest = i;
        }
        gap = 0;
    }
    start = after_longest;
    length = n - longest_gap;
}

// Output cell i reads inputs i - centre .. i + width - 1 - centre, so a span
// of input cells reaches outputs from width - 1 - centre before it to centre
// after it.
void widen_span(int& start, int& length, int width, int n) {
    if (length == 0) return;
    const int centre = width / 2;
    length += width - 1;
    if (length >= n) {
        start = 0;
        length = n;
        return;
    }
    start = wrap(static_cast<long>(start) - (width - 1 - centre), n);
}

}  // namespace

void PoseCells::find_active_box(const float* in, Span& x, Span& y, Span& th) {
    std::fill(active_x_.begin(), active_x_.end(), std::uint8_t{0});
    std::fill(active_y_.begin(), active_y_.end(), std::uint8_t{0});
    std::fill(active_th_.begin(), active_th_.end(), std::uint8_t{0});
    const std::size_t n = static_cast<std::size_t>(nxy_);
    for (int t = 0; t < nth_; ++t)
        for (int r = 0; r < nxy_; ++r) {
            const float* row = in + index(0, r, t);
            bool any = false;
            for (std::size_t c = 0; c < n; ++c)
                if (row[c] != 0.0f) {
                    active_x_[c] = 1;
                    any = true;
                }
            if (!any) continue;
            active_y_[static_cast<std::size_t>(r)] = 1;
            active_th_[static_cast<std::size_t>(t)] = 1;
        }
    covering_span(active_x_.data(), nxy_, x.start, x.length);
    covering_span(active_y_.data(), nxy_, y.start, y.length);
    covering_span(active_th_.data(), nth_, th.start, th.length);
}

// The vector convolution computes exactly the reference's sums, but only
// where they can be non-zero. Outside the box of non-zero input cells widened
// by the kernel along the axes convolved so far, every reference sum adds
// only zeros and is +0, so the cells there are not computed: the passes read
// a row of zeros instead, and the output is set to +0 at the end.
void PoseCells::convolve_vector(const std::vector<float>& kernel, const float* in, float* out, bool whole_grid) {
    Box box{{0, nxy_}, {0, nxy_}, {0, nth_}};
    if (!whole_grid) find_active_box(in, box.x, box.y, box.th);
    convolve_box(kernel, in, out, box);
}

PoseCells::Box PoseCells::convolve_box(const std::vector<float>& kernel, const float* in, float* out, Box in_box) {
    const Span x = in_box.x, y = in_box.y, th = in_box.th;
    const int width = static_cast<int>(kernel.size());
    Span x_out = x, y_out = y, th_out = th;
    widen_span(x_out.start, x_out.length, width, nxy_);
    widen_span(y_out.start, y_out.length, width, nxy_);
    widen_span(th_out.start, th_out.length, width, nth_);
    convolve_x(kernel, in, tmp_a_.data(), x_out, y, th);
    convolve_y(kernel, tmp_a_.data(), tmp_b_.data(), x_out, y, y_out, th);
    convolve_th(kernel, tmp_b_.data(), out, x_out, y_out, th, th_out);
    zero_outside(out, x_out, y_out, th_out);
    return Box{x_out, y_out, th_out};
}

void PoseCells::convolve_x(const std::vector<float>& kernel, const float* in, float* out, Span x_out, Span y,
                           Span th) {
    const int width = static_cast<int>(kernel.size()), centre = width / 2;
    float* pad = padded_line_.data();
    for (int k = 0; k < width; ++k) source_rows_[static_cast<std::size_t>(k)] = pad + k;
    for_each_run(th.start, th.length, nth_, [&](int t0, int tn) {
        for (int t = t0; t < t0 + tn; ++t)
            for_each_run(y.start, y.length, nxy_, [&](int r0, int rn) {
                for (int r = r0; r < r0 + rn; ++r) {
                    // The line with its wrap-around copied to both ends:
                    // pad[i + k] is the line's cell i + k - centre (mod n).
                    const float* line = in + index(0, r, t);
                    for (int j = 0; j < nxy_ + width - 1; ++j) pad[j] = line[wrap(j - centre, nxy_)];
                    float* dst = out + index(0, r, t);
                    for_each_run(x_out.start, x_out.length, nxy_, [&](int c0, int cn) {
                        weighted_sum_run(kernel.data(), width, source_rows_.data(), c0, dst + c0, cn);
                    });
                }
            });
    });
}

void PoseCells::convolve_y(const std::vector<float>& kernel, const float* in, float* out, Span x, Span y_in,
                           Span y_out, Span th) {
    const int width = static_cast<int>(kernel.size()), centre = width / 2;
    for_each_run(th.start, th.length, nth_, [&](int t0, int tn) {
        for (int t = t0; t < t0 + tn; ++t)
            for_each_run(y_out.start, y_out.length, nxy_, [&](int r0, int rn) {
                for (int r = r0; r < r0 + rn; ++r) {
                    for (int k = 0; k < width; ++k) {
                        const int src = wrap(r + k - centre, nxy_);
                        source_rows_[static_cast<std::size_t>(k)] =
                            span_contains(y_in.start, y_in.length, src, nxy_) ? in + index(0, src, t) : zero_row_.data();
                    }
                    float* dst = out + index(0, r, t);
                    for_each_run(x.start, x.length, nxy_, [&](int c0, int cn) {
                        weighted_sum_run(kernel.data(), width, source_rows_.data(), c0, dst + c0, cn);
                    });
                }
            });
    });
}

void PoseCells::convolve_th(const std::vector<float>& kernel, const float* in, float* out, Span x, Span y,
                            Span th_in, Span th_out) {
    const int width = static_cast<int>(kernel.size()), centre = width / 2;
    for_each_run(th_out.start, th_out.length, nth_, [&](int t0, int tn) {
        for (int t = t0; t < t0 + tn; ++t)
            for_each_run(y.start, y.length, nxy_, [&](int r0, int rn) {
                for (int r = r0; r < r0 + rn; ++r) {
                    for (int k = 0; k < width; ++k) {
                        const int src = wrap(t + k - centre, nth_);
                        source_rows_[static_cast<std::size_t>(k)] =
                            span_contains(th_in.start, th_in.length, src, nth_) ? in + index(0, r, src) : zero_row_.data();
                    }
                    float* dst = out + index(0, r, t);
                    for_each_run(x.start, x.length, nxy_, [&](int c0, int cn) {
                        weighted_sum_run(kernel.data(), width, source_rows_.data(), c0, dst + c0, cn);
                    });
                }
            });
    });
}

void PoseCells::zero_outside(float* out, Span x, Span y, Span th) {
    const std::size_t n = static_cast<std::size_t>(nxy_);
    for (int t = 0; t < nth_; ++t) {
        if (!span_contains(th.start, th.length, t, nth_)) {
            std::fill(out + index(0, 0, t), out + index(0, 0, t) + n * n, 0.0f);
            continue;
        }
        for (int r = 0; r < nxy_; ++r) {
            float* row = out + index(0, r, t);
            if (!span_contains(y.start, y.length, r, nxy_)) {
                std::fill(row, row + n, 0.0f);
                continue;
            }
            // The x span's complement: one run from its end round to its start.
            for_each_run(wrap(static_cast<long>(x.start) + x.length, nxy_), nxy_ - x.length, nxy_,
                         [&](int c0, int cn) { std::fill(row + c0, row + c0 + cn, 0.0f); });
        }
    }
}

void PoseCells::attract() {
    // Remember the peak in case global inhibition silences every cell.
    const std::size_t peak =
        static_cast<std::size_t>(std::max_element(activity_.begin(), activity_.end()) - activity_.begin());

    // Excitation: activity <- activity * W_exc (the result overwrites activity;
    // convolve only reads `in` in its first pass).
    // Inhibition: activity <- activity - activity * W_inh. The inhibition
    // lands in tmp_a_, which convolve's last pass is free to write.
    if (method_ == Convolution::vector_active_region) {
        // The box is found once per step: the excited activity is +0 outside
        // the activity's box widened by the excitation kernel, which is the
        // box the inhibition then starts from. Where a cell in it is +0 all
        // the same (an underflow), the sums there add zeros, as the reference
        // does, so the result is the same bit for bit.
        Box box;
        find_active_box(activity_.data(), box.x, box.y, box.th);
        box = convolve_box(excite_kernel_, activity_.data(), activity_.data(), box);
        convolve_box(inhibit_kernel_, activity_.data(), tmp_a_.data(), box);
    } else {
        convolve(excite_kernel_, activity_.data(), activity_.data());
        convolve(inhibit_kernel_, activity_.data(), tmp_a_.data());
    }
    const float global = static_cast<float>(p_.pc_global_inhib);
    double total = 0.0;
    for (std::size_t i = 0; i < activity_.size(); ++i) {
        const float v = activity_[i] - tmp_a_[i] - global;
        activity_[i] = v > 0.0f ? v : 0.0f;
        total += activity_[i];
    }
    if (total <= 0.0) {
        std::fill(activity_.begin(), activity_.end(), 0.0f);
        activity_[peak] = 1.0f;
        return;
    }
    const float scale = static_cast<float>(1.0 / total);
    for (float& v : activity_) v *= scale;
}

void PoseCells::translate_layers(double cells) {
    if (cells == 0.0) return;
    const std::size_t layer = static_cast<std::size_t>(nxy_) * static_cast<std::size_t>(nxy_);
    for (int th = 0; th < nth_; ++th) {
        const double dx = cells * layer_cos_[static_cast<std::size_t>(th)];
        const double dy = cells * layer_sin_[static_cast<std::size_t>(th)];
        const double ix = std::floor(dx), iy = std::floor(dy);
        const float fx = static_cast<float>(dx - ix), fy = static_cast<float>(dy - iy);
        // Shift by (ix, iy) whole cells then by (fx, fy) in [0,1): each output
        // cell takes its four source cells with weights that sum to 1.
        const int sx = wrap(static_cast<long>(ix), nxy_), sy = wrap(static_cast<long>(iy), nxy_);
        const float w00 = (1.0f - fx) * (1.0f - fy), w10 = fx * (1.0f - fy), w01 = (1.0f - fx) * fy, w11 = fx * fy;
        float* src = activity_.data() + static_cast<std::size_t>(th) * layer;
        float* dst = tmp_a_.data();
        for (int y = 0; y < nxy_; ++y) {
            const int ya = wrap(y - sy, nxy_), yb = wrap(y - sy - 1, nxy_);
            for (int x = 0; x < nxy_; ++x) {
                const int xa = wrap(x - sx, nxy_), xb = wrap(x - sx - 1, nxy_);
                const std::size_t n = static_cast<std::size_t>(nxy_);
                dst[static_cast<std::size_t>(y) * n + static_cast<std::size_t>(x)] =
                    w00 * src[static_cast<std::size_t>(ya) * n + static_cast<std::size_t>(xa)] +
                    w10 * src[static_cast<std::size_t>(ya) * n + static_cast<std::size_t>(xb)] +
                    w01 * src[static_cast<std::size_t>(yb) * n + static_cast<std::size_t>(xa)] +
                    w11 * src[static_cast<std::size_t>(yb) * n + static_cast<std::size_t>(xb)];
            }
        }
        std::copy(dst, dst + layer, src);
    }
}

void PoseCells::rotate_layers(double layers) {
    if (layers == 0.0) return;
    const double whole = std::floor(layers);
    const float frac = static_cast<float>(layers - whole);
    const int shift = wrap(static_cast<long>(whole), nth_);
    const std::size_t layer = static_cast<std::size_t>(nxy_) * static_cast<std::size_t>(nxy_);
    for (int th = 0; th < nth_; ++th) {
        const float* a = activity_.data() + static_cast<std::size_t>(wrap(th - shift, nth_)) * layer;
        const float* b = activity_.data() + static_cast<std::size_t>(wrap(th - shift - 1, nth_)) * layer;
        float* out = tmp_a_.data() + static_cast<std::size_t>(th) * layer;
        for (std::size_t i = 0; i < layer; ++i) out[i] = (1.0f - frac) * a[i] + frac * b[i];
    }
    std::copy(tmp_a_.begin(), tmp_a_.end(), activity_.begin());
}

void PoseCells::path_integrate(double vtrans, double vrot, double dt) {
    translate_layers(vtrans * dt / p_.pc_cell_x_size);
    rotate_layers(vrot * dt / (kTwoPi / nth_));
}

void PoseCells::step(double vtrans, double vrot, double dt) {
    attract();
    path_integrate(vtrans, vrot, dt);
}

void PoseCells::roll(int dx, int dy, int dth) {
    for (int th = 0; th < nth_; ++th)
        for (int y = 0; y < nxy_; ++y)
            for (int x = 0; x < nxy_; ++x)
                tmp_a_[index(wrap(x + dx, nxy_), wrap(y + dy, nxy_), wrap(th + dth, nth_))] = activity_[index(x, y, th)];
    std::copy(tmp_a_.begin(), tmp_a_.end(), activity_.begin());
}

CellPose PoseCells::best() const {
    const std::size_t peak =
        static_cast<std::size_t>(std::max_element(activity_.begin(), activity_.end()) - activity_.begin());
    const int px = static_cast<int>(peak % static_cast<std::size_t>(nxy_));
    const int py = static_cast<int>((peak / static_cast<std::size_t>(nxy_)) % static_cast<std::size_t>(nxy_));
    const int pt = static_cast<int>(peak / (static_cast<std::size_t>(nxy_) * static_cast<std::size_t>(nxy_)));
    const int hxy = std::min(kBestBoxHalf, (nxy_ - 1) / 2), hth = std::min(kBestBoxHalf, (nth_ - 1) / 2);

    // Marginal sums of the box along each axis...
    double mx[2 * kBestBoxHalf + 1] = {}, my[2 * kBestBoxHalf + 1] = {}, mt[2 * kBestBoxHalf + 1] = {};
    for (int dt = -hth; dt <= hth; ++dt) {
        const int t = wrap(pt + dt, nth_);
        for (int dy = -hxy; dy <= hxy; ++dy) {
            const int y = wrap(py + dy, nxy_);
            for (int dx = -hxy; dx <= hxy; ++dx) {
                const double v = activity_[index(wrap(px + dx, nxy_), y, t)];
                mx[dx + hxy] += v;
                my[dy + hxy] += v;
                mt[dt + hth] += v;
            }
        }
    }
    // ...then their circular means, so a packet across the wrap is averaged
    // correctly.
    auto circular_mean = [](const double* m, int half, int centre, int n) {
        double s = 0.0, c = 0.0;
        for (int d = -half; d <= half; ++d) {
            const double angle = kTwoPi * wrap(centre + d, n) / n;
            s += m[d + half] * std::sin(angle);
            c += m[d + half] * std::cos(angle);
        }
        return wrap_cells(std::atan2(s, c) * n / kTwoPi, n);
    };
    CellPose out;
    out.x = circular_mean(mx, hxy, px, nxy_);
    out.y = circular_mean(my, hxy, py, nxy_);
    out.th = circular_mean(mt, hth, pt, nth_);
    return out;
}

float PoseCells::distance(CellPose a, CellPose b) const {
    auto axis = [](float u, float v, int n) {
        float d = std::fabs(u - v);
        d = std::fmod(d, static_cast<float>(n));
        return std::min(d, static_cast<float>(n) - d);
    };
    const float dx = axis(a.x, b.x, nxy_), dy = axis(a.y, b.y, nxy_), dt = axis(a.th, b.th, nth_);
    return std::sqrt(dx * dx + dy * dy + dt * dt);
}

float PoseCells::sum() const {
    double total = 0.0;
    for (float v : activity_) total += v;
    return static_cast<float>(total);
}

}  // namespace ratslam
