#include "ratslam_drivers/compass.hpp"

#include <fcntl.h>
#include <linux/i2c-dev.h>

#include <cmath>
#include <cstdint>
#include <cstdio>

namespace ratslam::drivers {

namespace {

constexpr double kPi = 3.14159265358979323846;

// HMC5883L: Honeywell "3-Axis Digital Compass IC HMC5883L" datasheet (Form
// #900405 Rev E), Table 2 "Register List" and the register descriptions.
namespace hmc {
constexpr std::uint8_t kAddress = 0x1E;
constexpr std::uint8_t kConfigA = 0x00, kConfigB = 0x01, kMode = 0x02, kDataXMsb = 0x03,
                       kIdentA = 0x0A;
constexpr std::uint8_t kEightSamples15Hz = 0x70;  // CRA: MA = 11 (8 averaged), DO = 100 (15 Hz)
constexpr std::uint8_t kGain1090 = 0x20;          // CRB: GN = 001, +-1.3 Ga, 1090 LSB/Ga
constexpr std::uint8_t kContinuous = 0x00;        // MR: MD = 00
constexpr double kLsbPerGauss = 1090.0;
constexpr std::int16_t kOverflow = -4096;         // "data output register ... -4096" on overflow
}  // namespace hmc

// QMC5883L: QST "QMC5883L Three-Axis Magnetic Sensor" datasheet (Rev C),
// section 9 "Register Map".
namespace qmc {
constexpr std::uint8_t kAddress = 0x0D;
constexpr std::uint8_t kDataXLsb = 0x00, kControl1 = 0x09, kSetResetPeriod = 0x0B, kChipId = 0x0D;
constexpr std::uint8_t kChipIdValue = 0xFF;
constexpr std::uint8_t kStatusReady = 0x01, kStatusOverflow = 0x02;
// Control 1: OSR = 00 (512), RNG = 01 (8 G), ODR = 01 (50 Hz), MODE = 01 (continuous).
constexpr std::uint8_t kControl = 0x15;
constexpr std::uint8_t kSetResetRecommended = 0x01;  // "recommended that ... be written by 0x01"
constexpr double kLsbPerGauss = 3000.0;              // at RNG = 8 G
}  // namespace qmc

std::int16_t big_endian16(const std::uint8_t* p) {
    return static_cast<std::int16_t>(static_cast<std::uint16_t>(p[0] << 8 | p[1]));
}
std::int16_t little_endian16(const std::uint8_t* p) {
    return static_cast<std::int16_t>(static_cast<std::uint16_t>(p[1] << 8 | p[0]));
}

std::string hex(unsigned v) {
    char buf[8];
    std::snprintf(buf, sizeof buf, "0x%02X", v);
    return buf;
}

}  // namespace

bool I2cDevice::open(const std::string& bus, std::uint8_t address, std::string& error) {
    close();
    bus_ = bus;
    fd_ = sys_.open(bus.c_str(), O_RDWR);
    if (fd_ < 0) {
        error = bus + ": open: " + errno_text(fd_);
        fd_ = -1;
        return false;
    }
    // I2C_SLAVE takes the address itself as the argument, not a pointer to it.
    const int r = sys_.ioctl(fd_, I2C_SLAVE, reinterpret_cast<void*>(static_cast<std::uintptr_t>(address)));
    if (r < 0) {
        error = bus + ": I2C_SLAVE " + hex(address) + ": " + errno_text(r);
        close();
        return false;
    }
    return true;
}

void I2cDevice::close() {
    if (fd_ >= 0) sys_.close(fd_);
    fd_ = -1;
}

int I2cDevice::write_register(std::uint8_t reg, std::uint8_t value) {
    const std::uint8_t bytes[2] = {reg, value};
    const ssize_t n = sys_.write(fd_, bytes, 2);
    return n < 0 ? static_cast<int>(n) : n == 2 ? 0 : -EIO;
}

int I2cDevice::read_registers(std::uint8_t first, std::uint8_t* out, std::size_t count) {
    ssize_t n = sys_.write(fd_, &first, 1);
    if (n != 1) return n < 0 ? static_cast<int>(n) : -EIO;
    n = sys_.read(fd_, out, count);
    return n < 0 ? static_cast<int>(n) : static_cast<std::size_t>(n) == count ? 0 : -EIO;
}

bool Magnetometer::open(CompassChip chip, const std::string& bus, std::string& error) {
    chip_ = chip;
    const bool is_hmc = chip == CompassChip::kHmc5883l;
    const std::uint8_t address = is_hmc ? hmc::kAddress : qmc::kAddress;
    const std::string who = bus + " " + hex(address) + (is_hmc ? " (HMC5883L)" : " (QMC5883L)");
    if (!device_.open(bus, address, error)) return false;
    std::uint8_t id[3] = {};
    int r = is_hmc ? device_.read_registers(hmc::kIdentA, id, 3)
                   : device_.read_registers(qmc::kChipId, id, 1);
    if (r < 0) {
        error = who + ": reading the identity: " + errno_text(r) + " (nothing at that address?)";
        return false;
    }
    const bool identified = is_hmc ? (id[0] == 'H' && id[1] == '4' && id[2] == '3')
                                   : id[0] == qmc::kChipIdValue;
    if (!identified) {
        char found[64];
        if (is_hmc)
            std::snprintf(found, sizeof found, "0x%02X 0x%02X 0x%02X, expected 'H43'", id[0], id[1], id[2]);
        else
            std::snprintf(found, sizeof found, "0x%02X, expected 0xFF", id[0]);
        error = who + ": identity registers read " + found;
        return false;
    }
    if (is_hmc) {
        r = device_.write_register(hmc::kConfigA, hmc::kEightSamples15Hz);
        if (r == 0) r = device_.write_register(hmc::kConfigB, hmc::kGain1090);
        if (r == 0) r = device_.write_register(hmc::kMode, hmc::kContinuous);
    } else {
        r = device_.write_register(qmc::kSetResetPeriod, qmc::kSetResetRecommended);
        if (r == 0) r = device_.write_register(qmc::kControl1, qmc::kControl);
    }
    if (r < 0) {
        error = who + ": configuring: " + errno_text(r);
        return false;
    }
    return true;
}

CompassRead Magnetometer::read(MagneticField& out) {
    std::uint8_t b[7] = {};
    if (chip_ == CompassChip::kHmc5883l) {
        // X, Z, Y in that order, each MSB first.
        if (device_.read_registers(hmc::kDataXMsb, b, 6) < 0) return CompassRead::kBusError;
        const std::int16_t x = big_endian16(b), z = big_endian16(b + 2), y = big_endian16(b + 4);
        if (x == hmc::kOverflow || y == hmc::kOverflow || z == hmc::kOverflow)
            return CompassRead::kOverflow;
        out = {x / hmc::kLsbPerGauss, y / hmc::kLsbPerGauss, z / hmc::kLsbPerGauss};
        return CompassRead::kOk;
    }
    // X, Y, Z, each LSB first, then the status register, in one read.
    if (device_.read_registers(qmc::kDataXLsb, b, 7) < 0) return CompassRead::kBusError;
    if (!(b[6] & qmc::kStatusReady)) return CompassRead::kNotReady;
    if (b[6] & qmc::kStatusOverflow) return CompassRead::kOverflow;
    out = {little_endian16(b) / qmc::kLsbPerGauss, little_endian16(b + 2) / qmc::kLsbPerGauss,
           little_endian16(b + 4) / qmc::kLsbPerGauss};
    return CompassRead::kOk;
}

void HardIronCalibration::add(const MagneticField& field) {
    if (n_ == 0) {
        x0_ = field.x;
        y0_ = field.y;
        min_x_ = max_x_ = field.x;
        min_y_ = max_y_ = field.y;
    }
    ++n_;
    min_x_ = std::fmin(min_x_, field.x);
    max_x_ = std::fmax(max_x_, field.x);
    min_y_ = std::fmin(min_y_, field.y);
    max_y_ = std::fmax(max_y_, field.y);
    const double x = field.x - x0_, y = field.y - y0_;
    sx_ += x;
    sy_ += y;
    sxx_ += x * x;
    syy_ += y * y;
    sxy_ += x * y;
    sxxx_ += x * x * x;
    syyy_ += y * y * y;
    sxyy_ += x * y * y;
    sxxy_ += x * x * y;
}

bool HardIronCalibration::min_max(HardIronOffsets& out) const {
    if (n_ < 2 || !(max_x_ > min_x_) || !(max_y_ > min_y_)) return false;
    out = {(min_x_ + max_x_) / 2.0, (min_y_ + max_y_) / 2.0};
    return true;
}

bool HardIronCalibration::circle_fit(HardIronOffsets& out, double* radius) const {
    if (n_ < 3) return false;
    // Kasa: minimise sum (x^2 + y^2 + D x + E y + F)^2, a linear least-squares
    // problem in D, E, F; its normal equations are M [D E F]' = -v. The centre
    // is (-D/2, -E/2) and r^2 = (D^2 + E^2)/4 - F.
    const double n = static_cast<double>(n_);
    const double m[3][3] = {{sxx_, sxy_, sx_}, {sxy_, syy_, sy_}, {sx_, sy_, n}};
    const double v[3] = {-(sxxx_ + sxyy_), -(sxxy_ + syyy_), -(sxx_ + syy_)};
    auto det3 = [](const double a[3][3]) {
        return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
               a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
               a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    };
    const double det = det3(m);
    // Relative to the scale of the entries: collinear samples make M singular.
    const double scale = sxx_ + syy_;
    if (!(std::fabs(det) > 1e-12 * scale * scale * n)) return false;
    double solution[3];
    for (int c = 0; c < 3; ++c) {  // Cramer's rule
        double mc[3][3];
        for (int r = 0; r < 3; ++r)
            for (int k = 0; k < 3; ++k) mc[r][k] = k == c ? v[r] : m[r][k];
        solution[c] = det3(mc) / det;
    }
    const double cx = -solution[0] / 2.0, cy = -solution[1] / 2.0;
    const double r2 = cx * cx + cy * cy - solution[2];
    if (!(r2 > 0.0)) return false;
    out = {cx + x0_, cy + y0_};
    if (radius) *radius = std::sqrt(r2);
    return true;
}

double wrap_angle(double a) {
    a = std::remainder(a, 2.0 * kPi);  // [-pi, pi]
    return a <= -kPi ? a + 2.0 * kPi : a;
}

double heading(const MagneticField& field, const HardIronOffsets& offsets, bool z_down) {
    // The field is fixed in the world, so in the robot's axes it turns the
    // other way as the robot turns: a counter-clockwise heading is -atan2(y, x).
    const double x = field.x - offsets.x, y = field.y - offsets.y;
    return wrap_angle(z_down ? std::atan2(y, x) : std::atan2(-y, x));
}

double HeadingFusion::update(double wheel_vrot, double compass, double dt) {
    if (!(dt > 0.0)) return wheel_vrot;
    if (!started_) {
        started_ = true;
        heading_ = compass;
        return wheel_vrot;
    }
    const double predicted = heading_ + wheel_vrot * dt;
    // The fraction of the disagreement corrected in dt: 1 - exp(-gain dt),
    // which does not depend on how the time is cut into frames.
    const double alpha = 1.0 - std::exp(-gain_ * dt);
    const double correction = alpha * wrap_angle(compass - predicted);
    heading_ = wrap_angle(predicted + correction);
    return wheel_vrot + correction / dt;
}

double HeadingFusion::coast(double wheel_vrot, double dt) {
    if (started_ && dt > 0.0) heading_ = wrap_angle(heading_ + wheel_vrot * dt);
    return wheel_vrot;
}

CompassFusedOdometry::CompassFusedOdometry(OdometrySource& wheels, Magnetometer& compass,
                                           HardIronOffsets offsets, double gain_per_second,
                                           bool z_down)
    : wheels_(wheels), compass_(compass), offsets_(offsets), fusion_(gain_per_second), z_down_(z_down) {}

Motion CompassFusedOdometry::motion_until(double t) {
    Motion m = wheels_.motion_until(t);
    const double dt = started_ ? t - t_ : 0.0;
    started_ = true;
    t_ = t;
    ++stats_.reads;
    MagneticField field;
    if (compass_.read(field) != CompassRead::kOk) {
        ++stats_.failures;
        m.vrot = fusion_.coast(m.vrot, dt);
    } else {
        const double h = heading(field, offsets_, z_down_);
        if (dt > 0.0) m.vrot = fusion_.update(m.vrot, h, dt);
        else fusion_.update(0.0, h, 1.0);  // the first reading only sets the heading
    }
    // The fused heading, steadier than one reading, for the templates' compass.
    if (fusion_.started()) m.compass = fusion_.heading();
    return m;
}

Motion CompassOnlyOdometry::motion_until(double /*t*/) {
    Motion m;
    m.visual = true;
    ++stats_.reads;
    MagneticField field;
    if (compass_.read(field) != CompassRead::kOk) {
        ++stats_.failures;
        return m;  // no heading this frame: the match is not checked
    }
    m.compass = heading(field, offsets_, z_down_);
    return m;
}

}  // namespace ratslam::drivers
