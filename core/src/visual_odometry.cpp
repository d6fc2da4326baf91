#include "ratslam/visual_odometry.hpp"

#include <algorithm>
#include <cmath>

#include "ratslam/angles.hpp"

namespace ratslam {

namespace {
int resolve_max(int v, int full) { return v < 0 ? full : std::min(v, full); }
}  // namespace

VisualOdometry::VisualOdometry(const VisualOdometryParams& params, int image_width, int image_height)
    : p_(params),
      width_(image_width),
      trans_region_{params.vtrans_image_x_min, resolve_max(params.vtrans_image_x_max, image_width),
                    params.vtrans_image_y_min, resolve_max(params.vtrans_image_y_max, image_height)},
      rot_region_{params.vrot_image_x_min, resolve_max(params.vrot_image_x_max, image_width), params.vrot_image_y_min,
                  resolve_max(params.vrot_image_y_max, image_height)},
      trans_cur_(static_cast<std::size_t>(trans_region_.x1 - trans_region_.x0)),
      trans_prev_(trans_cur_.size()),
      rot_cur_(static_cast<std::size_t>(rot_region_.x1 - rot_region_.x0)),
      rot_prev_(rot_cur_.size()) {}

void VisualOdometry::profile(const ImageView& image, Region r, std::vector<float>& out) {
    // Mean intensity of each column of the region, in [0, 1].
    std::fill(out.begin(), out.end(), 0.0f);
    for (int y = r.y0; y < r.y1; ++y) {
        const std::uint8_t* row = image.row(y);
        for (int x = r.x0; x < r.x1; ++x) out[static_cast<std::size_t>(x - r.x0)] += row[x];
    }
    const float scale = 1.0f / (255.0f * static_cast<float>(r.y1 - r.y0));
    for (float& v : out) v *= scale;
}

void VisualOdometry::compare(const std::vector<float>& prev, const std::vector<float>& cur, int max_shift,
                             int& shift, float& difference) {
    const int n = static_cast<int>(cur.size());
    const int limit = std::min(max_shift, n / 2);
    shift = 0;
    difference = 1e30f;
    for (int s = -limit; s <= limit; ++s) {
        // cur[x] against prev[x - s] over the overlap.
        const int x0 = std::max(0, s), x1 = std::min(n, n + s);
        float sum = 0.0f;
        for (int x = x0; x < x1; ++x) sum += std::fabs(cur[static_cast<std::size_t>(x)] - prev[static_cast<std::size_t>(x - s)]);
        const float mean = sum / static_cast<float>(x1 - x0);
        if (mean < difference) {
            difference = mean;
            shift = s;
        }
    }
}

Odometry VisualOdometry::process(const ImageView& image, double dt) {
    profile(image, trans_region_, trans_cur_);
    profile(image, rot_region_, rot_cur_);
    Odometry odo;
    if (primed_ && dt > 0.0) {
        int shift = 0;
        float diff = 0.0f;
        compare(rot_prev_, rot_cur_, kMaxShift, shift, diff);
        // A scene moving right means the camera turned left (positive vrot).
        const double rad_per_column = p_.camera_fov_deg * kPi / 180.0 / static_cast<double>(width_);
        odo.vrot = static_cast<double>(shift) * rad_per_column / dt;
        compare(trans_prev_, trans_cur_, kMaxShift, shift, diff);
        // vtrans_scaling is calibrated per frame at the nominal camera_hz;
        // rescale the per-frame displacement to the real interval.
        const double displacement = std::min(static_cast<double>(diff) * p_.vtrans_scaling, p_.vtrans_max) / p_.camera_hz;
        odo.vtrans = displacement / dt;
    }
    std::swap(trans_prev_, trans_cur_);
    std::swap(rot_prev_, rot_cur_);
    primed_ = true;
    return odo;
}

double CompassHeading::fuse(double vrot, double compass, double dt, double gain_per_s) {
    if (!(gain_per_s > 0.0) || !(dt > 0.0)) return vrot;
    if (std::isnan(compass)) {
        heading_ = wrap_angle(heading_ + vrot * dt);
        return vrot;
    }
    if (!started_) {
        started_ = true;
        heading_ = compass;
        return vrot;
    }
    const double predicted = wrap_angle(heading_ + vrot * dt);
    const double correction = (1.0 - std::exp(-gain_per_s * dt)) * wrap_angle(compass - predicted);
    heading_ = wrap_angle(predicted + correction);
    return vrot + correction / dt;
}

void VisualOdometry::restore(bool primed, const std::vector<float>& trans, const std::vector<float>& rot) {
    // Profiles of another size (other regions configured) cannot be
    // compared: start afresh from the next frame instead.
    primed_ = primed && trans.size() == trans_prev_.size() && rot.size() == rot_prev_.size();
    if (primed_) {
        std::copy(trans.begin(), trans.end(), trans_prev_.begin());
        std::copy(rot.begin(), rot.end(), rot_prev_.begin());
    }
}

}  // namespace ratslam
