#include "ratslam_io/odometry_pairing.hpp"

#include <algorithm>
#include <utility>

namespace ratslam::io {

OdometryTrack::OdometryTrack(std::vector<TwistSample> samples) : samples_(std::move(samples)) {
    std::stable_sort(samples_.begin(), samples_.end(),
                     [](const TwistSample& a, const TwistSample& b) { return a.t < b.t; });
    // Keep the last of each run of equal stamps: move it to the run's front.
    std::vector<TwistSample> unique;
    unique.reserve(samples_.size());
    for (const TwistSample& s : samples_) {
        if (!unique.empty() && unique.back().t == s.t)
            unique.back() = s;
        else
            unique.push_back(s);
    }
    samples_ = std::move(unique);
}

MeanSpeeds OdometryTrack::mean(double t0, double t1) const {
    const double dt = t1 - t0;
    // The first sample after t0; the one before it is in effect at t0.
    auto it = std::upper_bound(samples_.begin(), samples_.end(), t0,
                               [](double t, const TwistSample& s) { return t < s.t; });
    MeanSpeeds held;  // standing still before the first sample
    if (it != samples_.begin()) held = MeanSpeeds{std::prev(it)->vtrans, std::prev(it)->vrot};
    if (it == samples_.end() || it->t >= t1) return held;  // one sample covers it all: exact

    MeanSpeeds sum;
    double from = t0;
    for (; it != samples_.end() && it->t < t1; ++it) {
        const double weight = (it->t - from) / dt;
        sum.vtrans += held.vtrans * weight;
        sum.vrot += held.vrot * weight;
        from = it->t;
        held = MeanSpeeds{it->vtrans, it->vrot};
    }
    const double weight = (t1 - from) / dt;
    sum.vtrans += held.vtrans * weight;
    sum.vrot += held.vrot * weight;
    return sum;
}

}  // namespace ratslam::io
