#include "ratslam_io/csv.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "test_util.hpp"

namespace ratslam::io {
namespace {

using test::TempDir;
using test::write_text;

std::string parse_error(const std::string& text, std::size_t columns = 3,
                        const char* header = "t,vtrans,vrot") {
    std::vector<double> v;
    std::string error;
    EXPECT_FALSE(parse_number_csv(text, "odometry.csv", header, columns, v, error)) << text;
    EXPECT_TRUE(v.empty());
    return error;
}

TEST(Csv, ParsesRows) {
    std::vector<double> v;
    std::string error;
    ASSERT_TRUE(parse_number_csv("t,vtrans,vrot\n0,1.5,-2e-3\n0.1, 2 ,+3\n", "o.csv",
                                 "t,vtrans,vrot", 3, v, error))
        << error;
    EXPECT_EQ(v, (std::vector<double>{0, 1.5, -2e-3, 0.1, 2, 3}));
}

TEST(Csv, AcceptsCrlfTrailingWhitespaceAndFinalBlankLines) {
    std::vector<double> v;
    std::string error;
    ASSERT_TRUE(parse_number_csv("t,vtrans,vrot  \r\n0,1,2\t\r\n1,2,3\r\n\r\n\n", "o.csv",
                                 "t,vtrans,vrot", 3, v, error))
        << error;
    EXPECT_EQ(v.size(), 6u);
    ASSERT_TRUE(parse_number_csv("t,vtrans,vrot\n5,6,7", "o.csv", "t,vtrans,vrot", 3, v, error))
        << error;  // no final newline
    EXPECT_EQ(v, (std::vector<double>{5, 6, 7}));
    ASSERT_TRUE(parse_number_csv("t,vtrans,vrot\n", "o.csv", "t,vtrans,vrot", 3, v, error));
    EXPECT_TRUE(v.empty());
}

TEST(Csv, WrongHeader) {
    EXPECT_EQ(parse_error("t,v,w\n0,1,2\n"),
              "odometry.csv:1: expected the header 't,vtrans,vrot', got 't,v,w'");
    EXPECT_EQ(parse_error("0,1,2\n"),
              "odometry.csv:1: expected the header 't,vtrans,vrot', got '0,1,2'");
    EXPECT_EQ(parse_error("t, vtrans, vrot\n"),
              "odometry.csv:1: expected the header 't,vtrans,vrot', got 't, vtrans, vrot'");
    EXPECT_EQ(parse_error(""), "odometry.csv: empty file, expected the header 't,vtrans,vrot'");
    EXPECT_EQ(parse_error("t,x,y\n", 4, "t,x,y,th"),
              "odometry.csv:1: expected the header 't,x,y,th', got 't,x,y'");
}

TEST(Csv, MalformedLinesNameTheLine) {
    const std::string head = "t,vtrans,vrot\n0,0,0\n";
    EXPECT_EQ(parse_error(head + "0.1,abc,0\n"),
              "odometry.csv:3: expected 3 numbers, got '0.1,abc,0'");
    EXPECT_EQ(parse_error(head + "0.1,1\n"), "odometry.csv:3: expected 3 numbers, got '0.1,1'");
    EXPECT_EQ(parse_error(head + "0.1,1,2,3\n"),
              "odometry.csv:3: expected 3 numbers, got '0.1,1,2,3'");
    EXPECT_EQ(parse_error(head + "0.1,1,\n"), "odometry.csv:3: expected 3 numbers, got '0.1,1,'");
    EXPECT_EQ(parse_error(head + "0.1,nan,0\n"),
              "odometry.csv:3: expected 3 numbers, got '0.1,nan,0'");
    EXPECT_EQ(parse_error(head + "0.1,inf,0\n"),
              "odometry.csv:3: expected 3 numbers, got '0.1,inf,0'");
    EXPECT_EQ(parse_error(head + "0.1,-inf,0\n"),
              "odometry.csv:3: expected 3 numbers, got '0.1,-inf,0'");
    EXPECT_EQ(parse_error(head + "0.1;1;0\n"), "odometry.csv:3: expected 3 numbers, got '0.1;1;0'");
    EXPECT_EQ(parse_error(head + "0.1,1e999,0\n"),
              "odometry.csv:3: expected 3 numbers, got '0.1,1e999,0'");
    EXPECT_EQ(parse_error(head + "\n0.2,0,0\n"), "odometry.csv:3: empty line inside the data");
}

TEST(Csv, OdometryFileAndIncreasingTime) {
    TempDir dir;
    const std::string path = dir / "odometry.csv";
    write_text(path, "t,vtrans,vrot\n0,0,0\n0.1,1,0.5\n0.25,2,-0.5\n");
    std::vector<OdometryRow> rows;
    std::string error;
    ASSERT_TRUE(read_odometry_csv(path, rows, error)) << error;
    ASSERT_EQ(rows.size(), 3u);
    EXPECT_DOUBLE_EQ(rows[2].t, 0.25);
    EXPECT_DOUBLE_EQ(rows[2].vtrans, 2.0);
    EXPECT_DOUBLE_EQ(rows[2].vrot, -0.5);

    write_text(path, "t,vtrans,vrot\n0,0,0\n0.1,1,0.5\n0.1,2,-0.5\n");
    EXPECT_FALSE(read_odometry_csv(path, rows, error));
    EXPECT_EQ(error, path + ":4: t 0.10000000000000001 is not greater than the previous row's t "
                            "0.10000000000000001 (timestamps must be strictly increasing)");
    write_text(path, "t,vtrans,vrot\n0,0,0\n-1,1,0.5\n");
    EXPECT_FALSE(read_odometry_csv(path, rows, error));
    EXPECT_THAT(error, ::testing::StartsWith(path + ":3: t -1 is not greater"));

    EXPECT_FALSE(read_odometry_csv(dir / "missing.csv", rows, error));
    EXPECT_THAT(error, ::testing::HasSubstr(dir / "missing.csv"));
}

TEST(Csv, GroundtruthFile) {
    TempDir dir;
    const std::string path = dir / "groundtruth.csv";
    write_text(path, "t,x,y,th\n0,1,2,3\n1,4,5,6\n");
    std::vector<Pose> rows;
    std::string error;
    ASSERT_TRUE(read_groundtruth_csv(path, rows, error)) << error;
    ASSERT_EQ(rows.size(), 2u);
    EXPECT_DOUBLE_EQ(rows[1].t, 1);
    EXPECT_DOUBLE_EQ(rows[1].x, 4);
    EXPECT_DOUBLE_EQ(rows[1].y, 5);
    EXPECT_DOUBLE_EQ(rows[1].th, 6);
    write_text(path, "t,x,y,th\n0,1,2,3\n1,4,5\n");
    EXPECT_FALSE(read_groundtruth_csv(path, rows, error));
    EXPECT_EQ(error, path + ":3: expected 4 numbers, got '1,4,5'");
}

}  // namespace
}  // namespace ratslam::io
