// An I2C magnetometer used as a compass: the HMC5883L (Honeywell) or the
// QMC5883L (QST) found on GY-271 boards, read through /dev/i2c-N, with a
// hard-iron calibration and the heading it gives; and the fusion of that
// heading with the wheel odometry's rotation (a complementary filter).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "ratslam_drivers/source.hpp"
#include "ratslam_drivers/sys.hpp"

namespace ratslam::drivers {

// One 7-bit I2C device on a Linux I2C bus (Documentation/i2c/dev-interface.rst):
// open the bus, I2C_SLAVE to address the device, then plain writes and reads;
// a register is read by writing its address, then reading (the chip's
// register pointer advances by itself).
class I2cDevice {
public:
    explicit I2cDevice(Sys& sys) : sys_(sys) {}
    ~I2cDevice() { close(); }
    I2cDevice(const I2cDevice&) = delete;
    I2cDevice& operator=(const I2cDevice&) = delete;

    bool open(const std::string& bus, std::uint8_t address, std::string& error);
    void close();
    // 0 or -errno.
    int write_register(std::uint8_t reg, std::uint8_t value);
    int read_registers(std::uint8_t first, std::uint8_t* out, std::size_t count);
    const std::string& bus() const { return bus_; }

private:
    Sys& sys_;
    int fd_ = -1;
    std::string bus_;
};

enum class CompassChip { kHmc5883l, kQmc5883l };

struct MagneticField {
    double x = 0.0, y = 0.0, z = 0.0;  // gauss, in the chip's axes
};

enum class CompassRead { kOk, kNotReady, kOverflow, kBusError };

class Magnetometer {
public:
    explicit Magnetometer(Sys& sys) : device_(sys) {}
    // Addresses the chip on `bus` (e.g. "/dev/i2c-1"), checks its identity
    // registers and starts continuous measurement. Errors name the bus, the
    // address and what was found.
    bool open(CompassChip chip, const std::string& bus, std::string& error);
    // One measurement (one I2C transaction); kNotReady when the QMC5883L has
    // no new data, kOverflow when an axis saturated.
    CompassRead read(MagneticField& out);
    CompassChip chip() const { return chip_; }

private:
    I2cDevice device_;
    CompassChip chip_ = CompassChip::kHmc5883l;
};

struct HardIronOffsets {
    double x = 0.0, y = 0.0;  // subtracted from the field before the heading is taken
};

// Hard-iron calibration from samples taken while the robot turns on the spot
// (at least one full turn). Keeps running sums only, so any number of samples
// costs constant memory.
class HardIronCalibration {
public:
    void add(const MagneticField& field);
    std::size_t samples() const { return n_; }
    // The middle of the extremes on each axis: simple, but each extreme is a single noisy sample.
    bool min_max(HardIronOffsets& out) const;
    // A least-squares circle through all samples (Kasa's algebraic fit): uses
    // every sample. False if they do not determine a circle (fewer than 3, on a line).
    bool circle_fit(HardIronOffsets& out, double* radius = nullptr) const;

private:
    std::size_t n_ = 0;
    double x0_ = 0.0, y0_ = 0.0;  // the first sample; sums are taken about it for precision
    double min_x_ = 0.0, max_x_ = 0.0, min_y_ = 0.0, max_y_ = 0.0;
    double sx_ = 0, sy_ = 0, sxx_ = 0, syy_ = 0, sxy_ = 0, sxxx_ = 0, syyy_ = 0, sxyy_ = 0, sxxy_ = 0;
};

// Heading (rad, counter-clockwise like vrot, wrapped to (-pi, pi]) of a chip
// mounted level with x forward and y to the left (z up); z_down for a chip
// mounted upside down. Its zero is wherever the field points, not the map's.
double heading(const MagneticField& field, const HardIronOffsets& offsets, bool z_down = false);

double wrap_angle(double a);

// Complementary filter on the heading: the wheels give the short-term turn,
// the compass pulls the integrated heading back towards itself with time
// constant 1/gain seconds (gain in 1/s). The compass is slow to trust near
// motors and steel, so the default is 0.2 /s (5 s); 0 ignores the compass.
class HeadingFusion {
public:
    explicit HeadingFusion(double gain_per_second = 0.2) : gain_(gain_per_second) {}
    // The fused rotational speed over an interval of dt seconds in which the
    // wheels measured wheel_vrot and at whose end the compass reads `compass`.
    double update(double wheel_vrot, double compass, double dt);
    // The wheels alone over dt (when the compass could not be read).
    double coast(double wheel_vrot, double dt);
    double heading() const { return heading_; }
    bool started() const { return started_; }  // a compass reading has set the heading

private:
    double gain_;
    bool started_ = false;
    double heading_ = 0.0;
};

struct CompassStats {
    std::uint64_t reads = 0;
    std::uint64_t failures = 0;  // not ready, overflow or bus errors: the wheels alone were used
};

// The wheel odometry with its rotation fused with the compass.
class CompassFusedOdometry final : public OdometrySource {
public:
    CompassFusedOdometry(OdometrySource& wheels, Magnetometer& compass, HardIronOffsets offsets,
                         double gain_per_second, bool z_down = false);
    int poll_fd() const override { return wheels_.poll_fd(); }
    bool drain() override { return wheels_.drain(); }
    Motion motion_until(double t) override;
    const std::string& last_error() const override { return wheels_.last_error(); }
    const CompassStats& stats() const { return stats_; }

private:
    OdometrySource& wheels_;
    Magnetometer& compass_;
    HardIronOffsets offsets_;
    HeadingFusion fusion_;
    bool z_down_;
    bool started_ = false;
    double t_ = 0.0;
    CompassStats stats_;
};

// The compass alone, for a robot without wheel encoders whose camera measures
// its motion (visual odometry): each frame's Motion is `visual`, with the
// heading read then for the templates (NaN when the chip cannot be read:
// not ready, saturated, bus error; counted).
class CompassOnlyOdometry final : public OdometrySource {
public:
    CompassOnlyOdometry(Magnetometer& compass, HardIronOffsets offsets, bool z_down = false)
        : compass_(compass), offsets_(offsets), z_down_(z_down) {}
    int poll_fd() const override { return -1; }
    bool drain() override { return true; }
    Motion motion_until(double t) override;
    const std::string& last_error() const override { return no_error_; }
    const CompassStats& stats() const { return stats_; }

private:
    Magnetometer& compass_;
    HardIronOffsets offsets_;
    bool z_down_;
    CompassStats stats_;
    std::string no_error_;
};

}  // namespace ratslam::drivers
