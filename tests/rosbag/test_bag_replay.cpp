// `ratslam replay BAG` against `ratslam replay DATASET` of the same data: the
// same map, file for file, for raw and compressed images, for a bag without
// odometry (visual odometry on both sides), for a bag whose topics are out of
// order in time, and for OpenRatSLAM's three shipped configs unchanged.
#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "bag_test_util.hpp"
#include "tool_test_util.hpp"

namespace ratslam::bag_test {
namespace {

using tools_test::read_json;
using tools_test::run_ratslam;
using tools_test::RunResult;
using tools_test::TempDir;

const char* const kMapFiles[] = {"experiences.csv", "links.csv", "trajectory.tum", "loop_closures.csv", "map.rsm"};

class BagReplay : public ::testing::Test {
protected:
    // Replays `input` into `out` with `extra` arguments; expects success.
    void replay(const fs::path& input, const fs::path& out, std::vector<std::string> extra = {}) {
        std::vector<std::string> args = {"replay", input.string(), "--out", out.string(), "--no-progress"};
        args.insert(args.end(), extra.begin(), extra.end());
        const RunResult r = run_ratslam(args, t_ / "logs");
        ASSERT_EQ(r.code, 0) << r.err;
        last_err_ = r.err;
    }

    // Writes `rec` as a bag in `style` and as a dataset, replays both with
    // `config`, and expects the same map.
    void expect_same_map(const Recording& rec, const BagStyle& style, const std::string& config,
                         std::vector<std::string> dataset_extra = {}) {
        write_text(t_ / "config.ini", config);
        write_bag(t_ / "rec.bag", rec, style);
        write_dataset(t_ / "dataset", as_read(rec, style.kind));
        const std::vector<std::string> with_config = {"--config", (t_ / "config.ini").string()};
        replay(t_ / "rec.bag", t_ / "from_bag", with_config);
        bag_err_ = last_err_;
        dataset_extra.insert(dataset_extra.end(), with_config.begin(), with_config.end());
        replay(t_ / "dataset", t_ / "from_dataset", dataset_extra);
        for (const char* name : kMapFiles) {
            const std::string a = read_text(t_ / "from_bag" / name), b = read_text(t_ / "from_dataset" / name);
            EXPECT_FALSE(a.empty()) << name;
            EXPECT_TRUE(a == b) << name << " differs between the bag's replay and the dataset's";
        }
        const auto summary = read_json(t_ / "from_bag" / "summary.json");
        EXPECT_EQ(summary["frames"], rec.frames.size()) << "a frame was dropped";
        experiences_ = read_json(t_ / "from_bag" / "summary.json")["experiences"].get<int>();
    }

    TempDir t_;
    std::string last_err_;
    std::string bag_err_;  // what the bag's replay said
    int experiences_ = 0;
};

TEST_F(BagReplay, RawMono8GivesTheDatasetsMap) {
    expect_same_map(make_recording(60), BagStyle{}, tiny_config());
    EXPECT_GT(experiences_, 2) << "the map should be more than a point";
    EXPECT_NE(bag_err_.find("bag topics: image /camera/image, odometry /odom"), std::string::npos) << bag_err_;
}

TEST_F(BagReplay, ColourRawImagesGiveTheDatasetsMap) {
    for (ImageKind kind : {ImageKind::Rgb8, ImageKind::Bgr8}) {
        BagStyle style;
        style.kind = kind;
        expect_same_map(make_recording(30), style, tiny_config());
        fs::remove_all(t_ / "from_bag");
        fs::remove_all(t_ / "from_dataset");
        fs::remove_all(t_ / "dataset");
    }
}

TEST_F(BagReplay, JpegCompressedGivesTheDatasetsMap) {
    BagStyle style;
    style.kind = ImageKind::Jpeg;
    style.image_topic = "/camera/image/compressed";
    expect_same_map(make_recording(60), style, tiny_config());
}

TEST_F(BagReplay, PngCompressedGivesTheDatasetsMap) {
    BagStyle style;
    style.kind = ImageKind::Png;
    style.image_topic = "/camera/image/compressed";
    expect_same_map(make_recording(40), style, tiny_config());
}

TEST_F(BagReplay, BagWithoutOdometryUsesVisualOdometry) {
    BagStyle style;
    style.odometry_topic = "";
    expect_same_map(make_recording(40), style, tiny_config(), {"--odometry", "visual"});
    EXPECT_NE(bag_err_.find("odometry none (visual odometry)"), std::string::npos) << bag_err_;
}

// `ratslam fleet` on bags without odometry (as OpenRatSLAM's own datasets
// often are): each robot maps with visual odometry, as replay does, instead
// of being refused.
TEST_F(BagReplay, AFleetOfBagsWithoutOdometryMapsWithVisualOdometry) {
    BagStyle style;
    style.odometry_topic = "";
    write_text(t_ / "config.ini", tiny_config());
    write_bag(t_ / "a.bag", make_recording(60), style);
    write_bag(t_ / "b.bag", make_recording(60), style);
    const RunResult r = run_ratslam({"fleet", (t_ / "a.bag").string(), (t_ / "b.bag").string(), "--config",
                                     (t_ / "config.ini").string(), "--out", (t_ / "fleet").string()},
                                    t_ / "logs");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.err.find("a.bag: no odometry: mapped with visual odometry"), std::string::npos) << r.err;
    const auto j = read_json(t_ / "fleet" / "fleet.json");
    ASSERT_EQ(j.at("robots").size(), 2u);
    for (const auto& robot : j.at("robots")) {
        EXPECT_EQ(robot.at("odometry"), "visual");
        EXPECT_EQ(robot.at("frames"), 60);
        EXPECT_GT(robot.at("experiences").get<int>(), 2) << robot.at("name");
    }
    // The camera moved the robot: its experiences are not all on one spot.
    const std::string csv = read_text(t_ / "fleet" / "a.bag" / "experiences.csv");
    double farthest = 0.0;
    std::size_t at = csv.find('\n');
    for (std::size_t next; at != std::string::npos && (next = csv.find('\n', at + 1)) != std::string::npos; at = next) {
        const std::string row = csv.substr(at + 1, next - at - 1);
        std::size_t c = 0;
        for (int k = 0; k < 4; ++k) c = row.find(',', c) + 1;  // id,robot,seq,t, then x,y
        const std::size_t comma = row.find(',', c);
        farthest = std::max(farthest, std::hypot(std::stod(row.substr(c)), std::stod(row.substr(comma + 1))));
    }
    EXPECT_GT(farthest, 0.5) << "every experience near the origin";
}

// Odometry received late and written after the images, newest first: it is
// still paired by stamp, so the map is the same as the in-order dataset's.
TEST_F(BagReplay, TopicsOutOfOrderInTimeGiveTheDatasetsMap) {
    BagStyle style;
    style.odometry_late = true;
    expect_same_map(make_recording(60), style, tiny_config());
}

TEST_F(BagReplay, ZeroStampsUseTheReceiveTimes) {
    BagStyle style;
    style.zero_stamps = true;
    expect_same_map(make_recording(30), style, tiny_config());
}

TEST_F(BagReplay, ExplicitTopicsOverrideTopicRoot) {
    BagStyle style;
    style.image_topic = "/robot7/front/image_raw";
    style.odometry_topic = "/robot7/wheels";
    write_bag(t_ / "rec.bag", make_recording(10), style);
    write_text(t_ / "config.ini", tiny_config());
    replay(t_ / "rec.bag", t_ / "out",
           {"--config", (t_ / "config.ini").string(), "--image-topic", "/robot7/front/image_raw", "--odom-topic",
            "robot7/wheels"});
    EXPECT_NE(last_err_.find("image /robot7/front/image_raw, odometry /robot7/wheels"), std::string::npos)
        << last_err_;
}

// OpenRatSLAM's dataset configs as shipped (tests/io/data), with a bag named
// the way each dataset's bag is (topics under its topic_root) and frames of
// the size its crop needs. The config beside the bag is found as for datasets.
TEST_F(BagReplay, OpenRatSlamConfigsRunUnchanged) {
    struct Case {
        const char* config;
        const char* image_topic;
        const char* odometry_topic;
        int width, height;
    };
    for (const Case& c : {Case{"config_irataus.txt", "/irat_red/camera/image/compressed", "/irat_red/odom", 416, 240},
                          Case{"config_stlucia.txt", "/camera/image/compressed", "/odom", 640, 480},
                          Case{"config_newcollege.txt", "/newcollege/camera/image", "/newcollege/odom", 640, 480}}) {
        SCOPED_TRACE(c.config);
        const std::string config = read_text(fs::path(RATSLAM_SOURCE_DIR) / "tests/io/data" / c.config);
        ASSERT_FALSE(config.empty());
        BagStyle style;
        style.kind = std::string(c.image_topic).find("compressed") != std::string::npos ? ImageKind::Jpeg
                                                                                        : ImageKind::Mono8;
        style.image_topic = c.image_topic;
        style.odometry_topic = c.odometry_topic;
        const fs::path dir = t_ / c.config;
        fs::create_directories(dir);
        write_text(dir / "config.ini", config);
        const Recording rec = make_recording(8, c.width, c.height);
        write_bag(dir / "dataset.bag", rec, style);
        write_dataset(dir / "dataset", as_read(rec, style.kind), config);
        replay(dir / "dataset.bag", dir / "from_bag");
        EXPECT_NE(last_err_.find(std::string("image ") + c.image_topic + ", odometry " + c.odometry_topic),
                  std::string::npos)
            << last_err_;
        replay(dir / "dataset", dir / "from_dataset");
        EXPECT_EQ(read_text(dir / "from_bag" / "map.rsm"), read_text(dir / "from_dataset" / "map.rsm"));
    }
}

}  // namespace
}  // namespace ratslam::bag_test
