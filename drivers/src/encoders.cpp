#include "ratslam_drivers/encoders.hpp"

namespace ratslam::drivers {

EncoderOdometry::EncoderOdometry(EdgeEventSource& source, const DiffDriveParams& params)
    : source_(source),
      left_(source.initial_level(kLeftA), source.initial_level(kLeftB)),
      right_(source.initial_level(kRightA), source.initial_level(kRightB)),
      odometry_(params) {}

bool EncoderOdometry::drain() {
    for (int batch = 0; batch < kMaxBatches; ++batch) {
        const int n = source_.read_events(batch_, kBatch);
        if (n < 0) return false;
        for (int i = 0; i < n; ++i) {
            const EdgeEvent& e = batch_[i];
            QuadratureDecoder& wheel = e.line < kRightA ? left_ : right_;
            wheel.edge(e.line % 2, e.rising);
        }
        if (n < kBatch) break;
    }
    return true;
}

Motion EncoderOdometry::motion_until(double t) {
    return odometry_.update(left_.counts().count, right_.counts().count, t);
}

}  // namespace ratslam::drivers
