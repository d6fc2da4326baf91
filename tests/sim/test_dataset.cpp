#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "ratslam_sim/dataset.hpp"
#include "ratslam_sim/scenarios.hpp"
#include "test_util.hpp"

using namespace ratslam::sim;
namespace fs = std::filesystem;

namespace {

Dataset small_dataset(int n, std::uint8_t fill) {
    Dataset d;
    for (int i = 0; i < n; ++i) {
        Image img;
        img.width = 4;
        img.height = 3;
        img.pixels.assign(12, static_cast<std::uint8_t>(fill + i));
        d.frames.push_back(img);
        Sample s;
        s.t = i * 0.1;
        s.x = i * 0.05;
        s.vtrans = i > 0 ? 0.5 : 0.0;
        d.samples.push_back(s);
    }
    d.config_ini = "[ratslam]\nvt_panoramic=0\n";
    d.source_md = "# test\n";
    return d;
}

std::vector<std::string> entries(const std::string& dir) {
    std::vector<std::string> v;
    for (const auto& e : fs::directory_iterator(dir)) v.push_back(e.path().filename().string());
    std::sort(v.begin(), v.end());
    return v;
}

}  // namespace

TEST(Dataset, WritesTheDocumentedLayout) {
    simtest::TempDir tmp;
    std::string err;
    ASSERT_TRUE(write_dataset(tmp / "d", small_dataset(3, 10), &err)) << err;
    EXPECT_EQ(entries(tmp.path()), (std::vector<std::string>{"d"}));  // no temporary left
    EXPECT_EQ(entries(tmp / "d"), (std::vector<std::string>{"SOURCE.md", "compass.csv", "config.ini", "frames",
                                                            "groundtruth.csv", "odometry.csv"}));
    EXPECT_EQ(entries(tmp / "d/frames"), (std::vector<std::string>{"000000.pgm", "000001.pgm", "000002.pgm"}));
    const std::string pgm = simtest::read_file(tmp / "d/frames/000001.pgm");
    EXPECT_EQ(pgm, std::string("P5\n4 3\n255\n") + std::string(12, static_cast<char>(11)));
    const std::string odo = simtest::read_file(tmp / "d/odometry.csv");
    EXPECT_EQ(odo, "t,vtrans,vrot\n0,0,0\n0.1,0.5,0\n0.2,0.5,0\n");
    const auto gt = simtest::read_csv(tmp / "d/groundtruth.csv");
    EXPECT_EQ(gt.header, "t,x,y,th");
    ASSERT_EQ(gt.rows.size(), 3u);
    EXPECT_EQ(gt.rows[2][1], 0.1);
    EXPECT_EQ(simtest::read_csv(tmp / "d/compass.csv").header, "t,heading");
}

TEST(Dataset, NumbersRoundTrip) {
    std::vector<Sample> s(2);
    s[1].t = 0.1;
    s[1].vtrans = 0.1 + 0.2;  // 0.30000000000000004
    s[1].vrot = -1.0 / 3.0;
    const auto c = simtest::parse_csv(odometry_csv(s));
    EXPECT_EQ(c.rows[1][1], 0.1 + 0.2);
    EXPECT_EQ(c.rows[1][2], -1.0 / 3.0);
}

TEST(Dataset, ReplacesAnExistingDatasetAtomically) {
    simtest::TempDir tmp;
    std::string err;
    ASSERT_TRUE(write_dataset(tmp / "d", small_dataset(3, 10), &err)) << err;
    ASSERT_TRUE(write_dataset(tmp / "d", small_dataset(2, 50), &err)) << err;
    EXPECT_EQ(entries(tmp.path()), (std::vector<std::string>{"d"}));
    EXPECT_EQ(entries(tmp / "d/frames").size(), 2u);
    EXPECT_EQ(simtest::read_file(tmp / "d/frames/000000.pgm").back(), static_cast<char>(50));
}

TEST(Dataset, FailureLeavesNothingHalfWrittenAndKeepsThePrevious) {
    simtest::TempDir tmp;
    std::string err;
    ASSERT_TRUE(write_dataset(tmp / "d", small_dataset(3, 10), &err)) << err;
    Dataset bad = small_dataset(3, 90);
    bad.samples.pop_back();  // inconsistent: refused
    EXPECT_FALSE(write_dataset(tmp / "d", bad, &err));
    EXPECT_FALSE(err.empty());
    EXPECT_EQ(entries(tmp.path()), (std::vector<std::string>{"d"}));
    EXPECT_EQ(simtest::read_file(tmp / "d/frames/000000.pgm").back(), static_cast<char>(10));
    EXPECT_FALSE(write_dataset(tmp / "new", bad, &err));
    EXPECT_EQ(entries(tmp.path()), (std::vector<std::string>{"d"}));
}

TEST(Dataset, IoErrorNamesTheFile) {
    simtest::TempDir tmp;
    { std::ofstream(tmp / "file") << "x"; }
    std::string err;
    EXPECT_FALSE(write_dataset(tmp / "file/sub", small_dataset(1, 0), &err));
    EXPECT_NE(err.find(tmp / "file"), std::string::npos) << err;
    EXPECT_FALSE(write_file_synced(tmp / "nodir/x.csv", "a", &err));
    EXPECT_NE(err.find(tmp / "nodir/x.csv"), std::string::npos) << err;
}

TEST(Dataset, GenerateRefusesToReplaceAForeignDirectory) {
    simtest::TempDir tmp;
    fs::create_directories(tmp / "out");
    { std::ofstream(tmp / "out/precious.txt") << "keep"; }
    std::string err;
    bool unknown = true;
    EXPECT_FALSE(generate("loop", tmp / "out", 1, &err, &unknown));
    EXPECT_FALSE(unknown);
    EXPECT_NE(err.find("refusing"), std::string::npos) << err;
    EXPECT_EQ(simtest::read_file(tmp / "out/precious.txt"), "keep");
    EXPECT_EQ(entries(tmp.path()), (std::vector<std::string>{"out"}));
    EXPECT_FALSE(generate("nope", tmp / "x", 1, &err, &unknown));
    EXPECT_TRUE(unknown);
    EXPECT_NE(err.find("unknown scenario"), std::string::npos);
}
