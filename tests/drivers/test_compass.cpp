// The compass against a fake I2C bus holding the chips' registers; the
// hard-iron calibration; the heading; the fusion with wheel odometry.
#include <gtest/gtest.h>
#include <linux/i2c-dev.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <map>

#include "fake_sys.hpp"
#include "ratslam_drivers/compass.hpp"

namespace ratslam::drivers {
namespace {

constexpr double kPi = 3.14159265358979323846;

// /dev/i2c-1 with chips at their addresses: a write sets the register
// pointer (then stores any further bytes there), a read returns registers
// from the pointer on; both advance it. An absent address NACKs (ENXIO).
class FakeI2c : public testing::FakeSys {
public:
    std::map<std::uint8_t, std::array<std::uint8_t, 256>> chips;
    std::vector<std::pair<std::uint8_t, std::uint8_t>> writes;  // (register, value)
    std::uint8_t address = 0;
    std::uint8_t pointer = 0;
    bool fail_reads = false;

    int ioctl(int, unsigned long request, void* arg) override {
        if (request != I2C_SLAVE) return -ENOTTY;
        address = static_cast<std::uint8_t>(reinterpret_cast<std::uintptr_t>(arg));
        log.push_back("I2C_SLAVE " + std::to_string(address));
        return 0;
    }

protected:
    int open_device(const char* path) override { return std::string(path) == "/dev/i2c-1" ? new_fd() : -ENOENT; }
    ssize_t write_device(int, const void* buf, std::size_t count) override {
        if (!chips.count(address)) return -ENXIO;
        const auto* b = static_cast<const std::uint8_t*>(buf);
        pointer = b[0];
        for (std::size_t i = 1; i < count; ++i) {
            writes.emplace_back(pointer, b[i]);
            chips[address][pointer++] = b[i];
        }
        return static_cast<ssize_t>(count);
    }
    ssize_t read_device(int, void* buf, std::size_t count) override {
        if (!chips.count(address) || fail_reads) return -ENXIO;
        auto* b = static_cast<std::uint8_t*>(buf);
        for (std::size_t i = 0; i < count; ++i) b[i] = chips[address][pointer++];
        return static_cast<ssize_t>(count);
    }
};

constexpr std::uint8_t kHmc = 0x1E, kQmc = 0x0D;

void put_hmc_identity(FakeI2c& bus) {
    auto& r = bus.chips[kHmc];
    r[0x0A] = 'H';
    r[0x0B] = '4';
    r[0x0C] = '3';
}
// X, Z, Y big-endian at 0x03 (HMC5883L datasheet, Table 2).
void put_hmc_field(FakeI2c& bus, std::int16_t x, std::int16_t y, std::int16_t z) {
    auto& r = bus.chips[kHmc];
    const std::int16_t v[3] = {x, z, y};
    for (int i = 0; i < 3; ++i) {
        r[static_cast<std::size_t>(3 + 2 * i)] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(v[i]) >> 8);
        r[static_cast<std::size_t>(4 + 2 * i)] = static_cast<std::uint8_t>(v[i] & 0xFF);
    }
}
// X, Y, Z little-endian at 0x00, status at 0x06, chip id 0xFF at 0x0D (QMC5883L datasheet).
void put_qmc_field(FakeI2c& bus, std::int16_t x, std::int16_t y, std::int16_t z, std::uint8_t status) {
    auto& r = bus.chips[kQmc];
    const std::int16_t v[3] = {x, y, z};
    for (int i = 0; i < 3; ++i) {
        r[static_cast<std::size_t>(2 * i)] = static_cast<std::uint8_t>(v[i] & 0xFF);
        r[static_cast<std::size_t>(2 * i + 1)] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(v[i]) >> 8);
    }
    r[6] = status;
    r[0x0D] = 0xFF;
}

TEST(Hmc5883l, IsIdentifiedConfiguredAndRead) {
    FakeI2c bus;
    put_hmc_identity(bus);
    put_hmc_field(bus, 1090, -545, 218);
    Magnetometer mag(bus);
    std::string error;
    ASSERT_TRUE(mag.open(CompassChip::kHmc5883l, "/dev/i2c-1", error)) << error;
    EXPECT_EQ(bus.log[1], "I2C_SLAVE 30");  // 0x1E
    // 8 samples averaged at 15 Hz, gain 1090 LSB/Ga, continuous mode.
    EXPECT_EQ(bus.writes, (std::vector<std::pair<std::uint8_t, std::uint8_t>>{{0x00, 0x70}, {0x01, 0x20}, {0x02, 0x00}}));
    MagneticField f;
    ASSERT_EQ(mag.read(f), CompassRead::kOk);
    EXPECT_DOUBLE_EQ(f.x, 1.0);
    EXPECT_DOUBLE_EQ(f.y, -0.5);
    EXPECT_DOUBLE_EQ(f.z, 0.2);
}

TEST(Hmc5883l, ASaturatedAxisIsOverflowNotAField) {
    FakeI2c bus;
    put_hmc_identity(bus);
    put_hmc_field(bus, 100, -4096, 0);
    Magnetometer mag(bus);
    std::string error;
    ASSERT_TRUE(mag.open(CompassChip::kHmc5883l, "/dev/i2c-1", error)) << error;
    MagneticField f;
    EXPECT_EQ(mag.read(f), CompassRead::kOverflow);
}

TEST(Hmc5883l, AnotherChipAtTheAddressIsRefusedWithWhatWasRead) {
    FakeI2c bus;
    bus.chips[kHmc][0x0A] = 0x12;
    Magnetometer mag(bus);
    std::string error;
    EXPECT_FALSE(mag.open(CompassChip::kHmc5883l, "/dev/i2c-1", error));
    EXPECT_NE(error.find("/dev/i2c-1 0x1E (HMC5883L): identity registers read 0x12"), std::string::npos) << error;
    EXPECT_TRUE(bus.writes.empty());  // nothing written to a chip we do not know
}

TEST(Qmc5883l, IsIdentifiedConfiguredAndRead) {
    FakeI2c bus;
    put_qmc_field(bus, 3000, 1500, -300, 0x01);
    Magnetometer mag(bus);
    std::string error;
    ASSERT_TRUE(mag.open(CompassChip::kQmc5883l, "/dev/i2c-1", error)) << error;
    EXPECT_EQ(bus.log[1], "I2C_SLAVE 13");  // 0x0D
    // SET/RESET period 0x01 as recommended; continuous, 50 Hz, 8 G, OSR 512.
    EXPECT_EQ(bus.writes, (std::vector<std::pair<std::uint8_t, std::uint8_t>>{{0x0B, 0x01}, {0x09, 0x15}}));
    MagneticField f;
    ASSERT_EQ(mag.read(f), CompassRead::kOk);
    EXPECT_DOUBLE_EQ(f.x, 1.0);
    EXPECT_DOUBLE_EQ(f.y, 0.5);
    EXPECT_DOUBLE_EQ(f.z, -0.1);
}

TEST(Qmc5883l, NoNewDataOrOverflowIsReportedFromTheStatusRegister) {
    FakeI2c bus;
    put_qmc_field(bus, 1, 2, 3, 0x00);
    Magnetometer mag(bus);
    std::string error;
    ASSERT_TRUE(mag.open(CompassChip::kQmc5883l, "/dev/i2c-1", error)) << error;
    MagneticField f;
    EXPECT_EQ(mag.read(f), CompassRead::kNotReady);
    bus.chips[kQmc][6] = 0x03;
    EXPECT_EQ(mag.read(f), CompassRead::kOverflow);
    bus.fail_reads = true;
    EXPECT_EQ(mag.read(f), CompassRead::kBusError);
}

TEST(Compass, NothingAtTheAddressIsRefusedNamingBusAndAddress) {
    FakeI2c bus;
    Magnetometer mag(bus);
    std::string error;
    EXPECT_FALSE(mag.open(CompassChip::kQmc5883l, "/dev/i2c-1", error));
    EXPECT_EQ(error.rfind("/dev/i2c-1 0x0D (QMC5883L): reading the identity", 0), 0u) << error;
    EXPECT_FALSE(mag.open(CompassChip::kQmc5883l, "/dev/i2c-7", error));
    EXPECT_EQ(error.rfind("/dev/i2c-7: open", 0), 0u) << error;
}

// Samples of a horizontal field of `radius` around a hard-iron offset, one full turn.
HardIronCalibration turn_on_the_spot(double ox, double oy, double radius, int samples, double noise) {
    HardIronCalibration cal;
    for (int i = 0; i < samples; ++i) {
        const double a = 2.0 * kPi * i / samples;
        // Deterministic "noise": a fixed ripple, worst at the axes' extremes.
        const double r = radius + noise * std::cos(7.0 * a);
        cal.add({ox + r * std::cos(a), oy + r * std::sin(a), 0.3});
    }
    return cal;
}

TEST(HardIron, MinMaxFindsTheCentreOfACleanTurn) {
    HardIronOffsets o;
    ASSERT_TRUE(turn_on_the_spot(0.12, -0.07, 0.25, 72, 0.0).min_max(o));
    EXPECT_NEAR(o.x, 0.12, 1e-9);
    EXPECT_NEAR(o.y, -0.07, 1e-9);
}

TEST(HardIron, TheCircleFitUsesEverySampleAndBeatsMinMaxOnNoise) {
    const HardIronCalibration cal = turn_on_the_spot(0.12, -0.07, 0.25, 360, 0.02);
    HardIronOffsets mm, fit;
    double radius = 0.0;
    ASSERT_TRUE(cal.min_max(mm));
    ASSERT_TRUE(cal.circle_fit(fit, &radius));
    EXPECT_NEAR(fit.x, 0.12, 1e-3);
    EXPECT_NEAR(fit.y, -0.07, 1e-3);
    EXPECT_NEAR(radius, 0.25, 1e-3);
    // The ripple peaks where min/max looks, so its error is larger.
    EXPECT_GT(std::hypot(mm.x - 0.12, mm.y + 0.07), 5 * std::hypot(fit.x - 0.12, fit.y + 0.07));
}

TEST(HardIron, TooFewOrCollinearSamplesDetermineNoCircle) {
    HardIronCalibration cal;
    HardIronOffsets o;
    cal.add({0.1, 0.1, 0});
    cal.add({0.2, 0.2, 0});
    EXPECT_FALSE(cal.circle_fit(o));
    cal.add({0.3, 0.3, 0});
    cal.add({0.4, 0.4, 0});
    EXPECT_FALSE(cal.circle_fit(o));
    HardIronCalibration flat;
    flat.add({0.1, 0.2, 0});
    flat.add({0.3, 0.2, 0});
    EXPECT_FALSE(flat.min_max(o));  // no spread in y
}

TEST(Heading, TurnsCounterClockwiseWithTheRobot) {
    // The robot turns left by 90 deg: the fixed field, seen from the robot, turns right.
    const HardIronOffsets o{0.1, 0.1};
    const double before = heading({0.1 + 0.3, 0.1, 0}, o);
    const double after = heading({0.1, 0.1 - 0.3, 0}, o);
    EXPECT_NEAR(wrap_angle(after - before), kPi / 2, 1e-12);
    EXPECT_NEAR(wrap_angle(heading({0.1, 0.1 - 0.3, 0}, o, true) - heading({0.4, 0.1, 0}, o, true)), -kPi / 2, 1e-12);
}

TEST(Heading, WrapAngleIsInTheHalfOpenInterval) {
    EXPECT_DOUBLE_EQ(wrap_angle(kPi), kPi);
    EXPECT_DOUBLE_EQ(wrap_angle(-kPi), kPi);
    EXPECT_NEAR(wrap_angle(3 * kPi / 2), -kPi / 2, 1e-12);
}

TEST(HeadingFusion, ZeroGainIsTheWheelsAlone) {
    HeadingFusion f(0.0);
    f.update(0.0, 0.0, 0.1);
    for (int i = 0; i < 10; ++i) EXPECT_DOUBLE_EQ(f.update(0.3, 2.0, 0.1), 0.3);
}

TEST(HeadingFusion, AWheelBiasIsPulledBackToTheCompass) {
    // The robot stands still; the wheels claim 0.05 rad/s, the compass says heading 1.0.
    HeadingFusion f(0.5);
    f.update(0.0, 1.0, 0.1);
    double integrated = 1.0;
    for (int i = 0; i < 600; ++i) integrated += f.update(0.05, 1.0, 0.1) * 0.1;
    // Steady state: the lag of a first-order filter, bias / gain, not the 3 rad of pure wheels.
    EXPECT_NEAR(integrated - 1.0, 0.05 / 0.5, 0.01);
    EXPECT_NEAR(f.heading(), integrated, 1e-9);
}

TEST(HeadingFusion, TheCorrectionDoesNotDependOnTheFrameRate) {
    HeadingFusion coarse(0.5), fine(0.5);
    coarse.update(0.0, 0.0, 0.1);
    fine.update(0.0, 0.0, 0.1);
    double a = 0.0, b = 0.0;
    a += coarse.update(0.0, 0.4, 1.0) * 1.0;
    for (int i = 0; i < 10; ++i) b += fine.update(0.0, 0.4, 0.1) * 0.1;
    EXPECT_NEAR(a, b, 1e-12);
}

TEST(HeadingFusion, ACompassCrossingPlusMinusPiIsNotAFullTurn) {
    HeadingFusion f(100.0);  // trust the compass nearly at once
    f.update(0.0, kPi - 0.05, 0.1);
    const double vrot = f.update(0.0, -kPi + 0.05, 0.1);  // +0.1 rad across the wrap
    EXPECT_NEAR(vrot, 0.1 / 0.1, 1e-3);  // not (0.1 - 2 pi) / 0.1
}

// An OdometrySource that reports what it is told.
class FixedWheels final : public OdometrySource {
public:
    Motion next;
    std::string error;
    int poll_fd() const override { return 5; }
    bool drain() override { return true; }
    Motion motion_until(double) override { return next; }
    const std::string& last_error() const override { return error; }
};

TEST(CompassFusedOdometry, FusesTheRotationAndFallsBackToTheWheelsWhenTheCompassFails) {
    FakeI2c bus;
    put_qmc_field(bus, 3000, 0, 0, 0x01);  // heading 0
    Magnetometer mag(bus);
    std::string error;
    ASSERT_TRUE(mag.open(CompassChip::kQmc5883l, "/dev/i2c-1", error)) << error;
    FixedWheels wheels;
    CompassFusedOdometry odo(wheels, mag, {0.0, 0.0}, 1e6);  // the compass wins at once
    odo.motion_until(0.0);
    wheels.next = {0.2, 0.5};
    const Motion still = odo.motion_until(0.1);  // wheels turn, the compass does not
    EXPECT_DOUBLE_EQ(still.vtrans, 0.2);
    EXPECT_NEAR(still.vrot, 0.0, 1e-9);
    bus.chips[kQmc][6] = 0x00;  // no data
    EXPECT_DOUBLE_EQ(odo.motion_until(0.2).vrot, 0.5);
    EXPECT_EQ(odo.stats().failures, 1u);
    EXPECT_EQ(odo.poll_fd(), 5);
}

// Real hardware: set RATSLAM_TEST_I2C_BUS (e.g. /dev/i2c-1) and RATSLAM_TEST_COMPASS (HMC5883L or QMC5883L).
TEST(CompassHardware, ReadsARealChip) {
    const char* bus = std::getenv("RATSLAM_TEST_I2C_BUS");
    const char* chip = std::getenv("RATSLAM_TEST_COMPASS");
    if (!bus || !chip || ::access(bus, R_OK | W_OK) != 0) GTEST_SKIP() << "no compass configured (RATSLAM_TEST_I2C_BUS, RATSLAM_TEST_COMPASS)";
    Magnetometer mag(real_sys());
    std::string error;
    ASSERT_TRUE(mag.open(std::string(chip) == "QMC5883L" ? CompassChip::kQmc5883l : CompassChip::kHmc5883l, bus, error)) << error;
    MagneticField f;
    CompassRead r = CompassRead::kNotReady;
    for (int i = 0; i < 50 && r == CompassRead::kNotReady; ++i) {
        r = mag.read(f);
        ::usleep(20000);
    }
    EXPECT_EQ(r, CompassRead::kOk);
}

}  // namespace
}  // namespace ratslam::drivers
