// Where `ratslam replay` takes its frames from: a dataset directory, a video
// file with its odometry CSV, or a ROS 1 bag. Every source yields the same
// Frame (8-bit grey pixels, timestamp, mean speeds since the previous frame),
// so the replay loop does not know which one it reads.
//
// This header is also compiled as C++17 (the ROS message headers need it).
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "ratslam_io/dataset.hpp"

namespace ratslam::io {

class FrameSource {
public:
    virtual ~FrameSource() = default;
    // The next frame, in the order a robot would have received it. False at
    // the end (`error` empty) or on an error (`error` names file, topic or
    // frame and the problem).
    virtual bool next(Frame& out, std::string& error) = 0;
    virtual std::size_t size() const = 0;  // number of frames
    virtual int width() const = 0;         // of every frame
    virtual int height() const = 0;
    // False when the recording has no odometry (a bag without an odometry
    // topic): the frames' vtrans and vrot are then 0 and the caller must use
    // visual odometry.
    virtual bool has_odometry() const = 0;
    // What was opened and how, for the log ("" when there is nothing to say),
    // e.g. "bag topics: image /irat_red/camera/image/compressed, odometry /irat_red/odom".
    virtual std::string description() const = 0;
};

// Which topics of a bag to read. Empty topics are found from `topic_root` the
// way OpenRatSLAM names them (docs/formats.md, "ROS 1 bags").
struct BagTopics {
    std::string image;       // --image-topic; empty: from topic_root
    std::string odometry;    // --odom-topic; empty: <root>/odom if the bag has it
    std::string topic_root;  // OpenRatSLAM's [general] topic_root
};

// True if `path` names a ROS 1 bag: a ".bag" extension, or a file that starts
// with the bag format's magic line "#ROSBAG V2.0".
bool is_rosbag(const std::string& path);

// True if this build reads and writes ROS 1 bags (RATSLAM_WITH_ROSBAG).
bool have_rosbag_support();

// The sentence given when a bag is used in a build without bag support.
std::string no_rosbag_support_error(const std::string& path);

// Opens a dataset directory, a video file or (with bag support) a bag.
// Returns nullptr with `error` set on failure.
std::unique_ptr<FrameSource> open_frame_source(const std::string& path, const BagTopics& topics,
                                               std::string& error);

// Writes every frame of `source` as a dataset directory (docs/formats.md):
// frames/NNNNNN.pgm and odometry.csv (zeros when the source has no odometry).
// `dir` must not exist yet or be empty; the directory is built under a
// temporary name and renamed into place, so a failure leaves nothing.
bool write_dataset_directory(FrameSource& source, const std::string& dir, std::string& error);

// The topics a written bag uses (OpenRatSLAM's names with an empty topic_root).
struct BagWriteTopics {
    std::string image = "/camera/image";
    std::string odometry = "/odom";
};

// Writes every frame of `source` into a new ROS 1 bag at `path` (atomically):
// a sensor_msgs/Image (mono8) per frame and, when the source has odometry, a
// nav_msgs/Odometry per frame interval, stamped so that reading the bag back
// pairs the same speeds with the same frames (docs/formats.md). Stamps must be
// positive (a ROS time); `time_offset` (s) is added to every stamp.
// Without bag support, fails with no_rosbag_support_error().
bool write_rosbag(FrameSource& source, const std::string& path, const BagWriteTopics& topics,
                  double time_offset, std::string& error);

}  // namespace ratslam::io
