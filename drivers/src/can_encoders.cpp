#include "ratslam_drivers/can_encoders.hpp"

#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>

#include <cerrno>
#include <cstring>

#include "error_text.hpp"

namespace ratslam::drivers {

namespace {

std::uint32_t frame_id(const can_frame& frame) {
    return frame.can_id & ((frame.can_id & CAN_EFF_FLAG) ? CAN_EFF_MASK : CAN_SFF_MASK);
}

std::int64_t sign_extend(std::uint64_t value, unsigned bits) {
    const std::uint64_t sign = std::uint64_t{1} << (bits - 1);
    return static_cast<std::int64_t>((value ^ sign)) - static_cast<std::int64_t>(sign);
}

}  // namespace

std::string check(const CanCounterField& field, const std::string& name) {
    if (field.width < 1 || field.width > 4)
        return name + ": width " + std::to_string(field.width) + " is not 1 to 4 bytes";
    if (field.offset + field.width > CAN_MAX_DLEN)
        return name + ": offset " + std::to_string(field.offset) + " + width " +
               std::to_string(field.width) + " exceeds the 8-byte payload";
    if (field.id > (field.extended ? CAN_EFF_MASK : CAN_SFF_MASK))
        return name + ": id " + std::to_string(field.id) + " does not fit in " +
               (field.extended ? "29" : "11") + " bits";
    return {};
}

bool parse_counter(const CanCounterField& field, const can_frame& frame, std::int64_t& value) {
    if (frame.can_id & (CAN_RTR_FLAG | CAN_ERR_FLAG)) return false;
    if (((frame.can_id & CAN_EFF_FLAG) != 0) != field.extended || frame_id(frame) != field.id)
        return false;
    if (frame.len < field.offset + field.width) return false;
    std::uint64_t raw = 0;
    for (unsigned i = 0; i < field.width; ++i) {
        const unsigned byte = field.big_endian ? i : field.width - 1 - i;
        raw = (raw << 8) | frame.data[field.offset + byte];
    }
    value = field.is_signed ? sign_extend(raw, 8 * field.width) : static_cast<std::int64_t>(raw);
    return true;
}

void WheelCount::report(std::int64_t value) {
    if (field_.is_delta) {
        total_ += value;
        return;
    }
    if (started_) {
        // The step modulo 2^bits, read as the shortest signed step.
        const unsigned bits = 8 * field_.width;
        const std::uint64_t mask = bits == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << bits) - 1;
        const std::uint64_t step = (static_cast<std::uint64_t>(value) - static_cast<std::uint64_t>(last_)) & mask;
        total_ += sign_extend(step, bits);
    }
    started_ = true;
    last_ = value;
}

CanEncoderOdometry::CanEncoderOdometry(Sys& sys, const DiffDriveParams& params)
    : sys_(sys), odometry_(params) {
    error_.reserve(256);
}

CanEncoderOdometry::~CanEncoderOdometry() { close(); }

void CanEncoderOdometry::close() {
    if (fd_ >= 0) sys_.close(fd_);
    fd_ = -1;
}

bool CanEncoderOdometry::open(const CanEncoderConfig& config, std::string& error) {
    close();
    for (const std::string& problem : {check(config.left, "left"), check(config.right, "right")})
        if (!problem.empty()) {
            error = config.interface + ": " + problem;
            return false;
        }
    if (config.interface.empty() || config.interface.size() >= IFNAMSIZ) {
        error = "'" + config.interface + "': not a network interface name";
        return false;
    }
    config_ = config;
    left_ = WheelCount(config.left);
    right_ = WheelCount(config.right);
    auto fail = [&](const char* step, int r) {
        error = config.interface + ": " + step + ": " + errno_text(r);
        close();
        return false;
    };
    fd_ = sys_.socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK, CAN_RAW);
    if (fd_ < 0) {
        const int r = fd_;
        fd_ = -1;
        return fail("socket(PF_CAN) (is the can module loaded?)", r);
    }
    ifreq ifr{};
    std::memcpy(ifr.ifr_name, config.interface.c_str(), config.interface.size());
    int r = sys_.ioctl(fd_, SIOCGIFINDEX, &ifr);
    if (r < 0) return fail("no such CAN interface", r);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    r = sys_.bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
    if (r < 0) return fail("bind", r);
    // Only the two ids reach us; the kernel drops the rest of the bus traffic.
    can_filter filters[2];
    int n = 0;
    for (const CanCounterField* f : {&config.left, &config.right}) {
        const std::uint32_t flag = f->extended ? CAN_EFF_FLAG : 0;
        filters[n++] = {f->id | flag, (f->extended ? CAN_EFF_MASK : CAN_SFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG};
    }
    r = sys_.setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, filters,
                        static_cast<socklen_t>(sizeof(can_filter) * static_cast<unsigned>(n)));
    if (r < 0) return fail("setsockopt(CAN_RAW_FILTER)", r);
    return true;
}

void CanEncoderOdometry::take(const can_frame& frame) {
    ++stats_.frames;
    std::int64_t value = 0;
    // Both fields may live in one frame, at different offsets.
    if (parse_counter(config_.left, frame, value)) {
        left_.report(value);
        ++stats_.used;
    }
    if (parse_counter(config_.right, frame, value)) {
        right_.report(value);
        if (config_.right.id != config_.left.id || config_.right.extended != config_.left.extended)
            ++stats_.used;
    }
}

bool CanEncoderOdometry::drain() {
    if (fd_ < 0) return false;
    for (int i = 0; i < kMaxFramesPerDrain; ++i) {
        can_frame frame{};
        const ssize_t n = sys_.read(fd_, &frame, sizeof frame);
        if (n == -EAGAIN) return true;
        if (n < 0) {
            detail::format_into(error_, "%s: read: %s", config_.interface.c_str(),
                                errno_text(static_cast<int>(n)));
            return false;
        }
        if (static_cast<std::size_t>(n) == sizeof frame) take(frame);
    }
    return true;
}

Motion CanEncoderOdometry::motion_until(double t) {
    return odometry_.update(left_.total(), right_.total(), t);
}

}  // namespace ratslam::drivers
