#include "ratslam_drivers/playback.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>

#include "error_text.hpp"
#include "ratslam_io/dataset.hpp"
#include "ratslam_sim/scenarios.hpp"

namespace ratslam::drivers {

Playback::Playback(Sys& sys, double rate) : sys_(sys), rate_(rate) { error_.reserve(512); }

Playback::~Playback() {
    if (timer_fd_ >= 0) sys_.close(timer_fd_);
}

bool Playback::start(int width, int height, std::string& error) {
    width_ = width;
    height_ = height;
    index_ = 0;
    have_t_ = false;
    if (!(rate_ >= 0.0) || !std::isfinite(rate_)) {
        error = "playback rate must be a finite number >= 0";
        return false;
    }
    if (rate_ == 0.0) return true;  // unpaced: no timer
    if (timer_fd_ < 0) {
        timer_fd_ = sys_.timerfd_create();
        if (timer_fd_ < 0) {
            error = std::string("timerfd_create: ") + errno_text(timer_fd_);
            timer_fd_ = -1;
            return false;
        }
    }
    const int r = sys_.timerfd_arm(timer_fd_, 0);  // the first frame is due at once
    if (r < 0) error = std::string("timerfd_settime: ") + errno_text(r);
    return r == 0;
}

ReadResult Playback::read(GreyFrame& out) {
    if (out.width != width_ || out.height != height_) return ReadResult::kError;
    if (rate_ > 0.0) {
        std::uint64_t expirations = 0;
        if (sys_.read(timer_fd_, &expirations, sizeof expirations) == -EAGAIN) return ReadResult::kNone;
    }
    Motion motion;
    const ReadResult r = next(out, motion);
    if (r != ReadResult::kFrame) return r;
    out.sequence = static_cast<std::uint32_t>(index_);
    ++index_;
    odometry_.set(motion);
    if (rate_ > 0.0) {
        // The next frame is due after this frame's interval, divided by the rate;
        // read() waits for it via the timer, so the loop just polls.
        const double dt = have_t_ ? out.t - last_t_ : 0.0;
        sys_.timerfd_arm(timer_fd_, static_cast<std::int64_t>(std::llround(dt / rate_ * 1e9)));
    }
    have_t_ = true;
    last_t_ = out.t;
    return ReadResult::kFrame;
}

ReadResult Playback::skip(std::size_t count, GreyFrame& scratch) {
    if (scratch.width != width_ || scratch.height != height_) return ReadResult::kError;
    for (std::size_t i = 0; i < count; ++i) {
        Motion motion;
        const ReadResult r = next(scratch, motion);
        if (r != ReadResult::kFrame) return r;
        ++index_;
        have_t_ = true;
        last_t_ = scratch.t;
    }
    return ReadResult::kFrame;
}

struct DatasetPlayback::Reader {
    io::DatasetReader reader;
    io::Frame frame;
};

DatasetPlayback::DatasetPlayback(Sys& sys, double rate) : Playback(sys, rate) {}
DatasetPlayback::~DatasetPlayback() = default;

bool DatasetPlayback::open(const std::string& path, std::string& error) {
    reader_ = std::make_unique<Reader>();
    if (!reader_->reader.open(path, error)) return false;
    reader_->frame.pixels.reserve(static_cast<std::size_t>(reader_->reader.width()) *
                                  static_cast<std::size_t>(reader_->reader.height()));
    return start(reader_->reader.width(), reader_->reader.height(), error);
}

ReadResult DatasetPlayback::next(GreyFrame& out, Motion& motion) {
    std::string error;
    if (!reader_->reader.next(reader_->frame, error)) {
        if (error.empty()) return ReadResult::kEnd;
        detail::format_into(error_, "%s", error.c_str());
        return ReadResult::kError;
    }
    const io::Frame& f = reader_->frame;
    std::memcpy(out.pixels.data(), f.pixels.data(), out.pixels.size());
    out.t = f.t;
    motion = {f.vtrans, f.vrot, f.compass};
    return ReadResult::kFrame;
}

struct SimPlayback::Run {
    sim::Dataset data;
};

SimPlayback::SimPlayback(Sys& sys, double rate) : Playback(sys, rate) {}
SimPlayback::~SimPlayback() = default;

bool SimPlayback::open(const std::string& scenario, const std::string& run, std::uint64_t seed,
                       std::string& error) {
    sim::Scenario s;
    if (!sim::build_scenario(scenario, seed, s)) {
        error = "simulator: unknown scenario '" + scenario + "'";
        return false;
    }
    const sim::RobotRun* chosen = nullptr;
    for (const auto& r : s.runs)
        if (run.empty() || r.name == run) {
            chosen = &r;
            break;
        }
    if (!chosen) {
        error = "simulator: scenario '" + scenario + "' has no run '" + run + "'";
        return false;
    }
    run_ = std::make_unique<Run>();
    run_->data = sim::simulate_run(s, *chosen);
    if (run_->data.frames.empty()) {
        error = "simulator: scenario '" + scenario + "' run '" + chosen->name + "' has no frames";
        return false;
    }
    return start(run_->data.frames[0].width, run_->data.frames[0].height, error);
}

ReadResult SimPlayback::next(GreyFrame& out, Motion& motion) {
    if (index_ >= run_->data.frames.size()) return ReadResult::kEnd;
    const sim::Image& image = run_->data.frames[index_];
    const sim::Sample& sample = run_->data.samples[index_];
    std::memcpy(out.pixels.data(), image.pixels.data(), out.pixels.size());
    out.t = sample.t;
    motion = {sample.vtrans, sample.vrot, sample.compass};
    return ReadResult::kFrame;
}

}  // namespace ratslam::drivers
