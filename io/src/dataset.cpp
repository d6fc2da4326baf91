#include "ratslam_io/dataset.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <optional>
#include <system_error>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace fs = std::filesystem;

namespace ratslam::io {

namespace {

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

std::string lower(std::string s) {
    for (char& c : s) {
        if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
    }
    return s;
}

bool is_frame_extension(const std::string& ext) {
    const std::string e = lower(ext);
    return e == ".pgm" || e == ".png";
}

// "000042" for 42: at least six digits.
std::string frame_stem(std::size_t index) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%06zu", index);
    return buf;
}

// Parses a canonical frame stem (six digits, more only without a leading zero).
std::optional<std::size_t> parse_frame_stem(const std::string& stem) {
    if (stem.size() < 6 || stem.size() > 15) return std::nullopt;
    if (!std::all_of(stem.begin(), stem.end(), [](char c) { return c >= '0' && c <= '9'; })) {
        return std::nullopt;
    }
    if (stem.size() > 6 && stem.front() == '0') return std::nullopt;
    std::size_t v = 0;
    for (char c : stem) v = v * 10 + static_cast<std::size_t>(c - '0');
    return v;
}

// Converts any decoded image to single-channel 8-bit grey. `grey` may share
// its data with `in` afterwards (no copy when `in` already is 8-bit grey).
bool to_grey8(const cv::Mat& in, cv::Mat& grey, cv::Mat& scratch) {
    if (in.empty()) return false;
    const int depth = in.depth();
    if (depth != CV_8U && depth != CV_16U && depth != CV_32F && depth != CV_64F) return false;
    const cv::Mat* src = &in;
    if (in.channels() == 3 || in.channels() == 4) {
        const int code = in.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY;
        cv::Mat& dst = depth == CV_8U ? grey : scratch;
        cv::cvtColor(in, dst, code);
        if (depth == CV_8U) return true;
        src = &scratch;
    } else if (in.channels() != 1) {
        return false;
    }
    if (depth == CV_8U) {
        grey = *src;  // shares the data
    } else {
        // 16-bit: the high byte; float images are taken to be in [0, 1].
        src->convertTo(grey, CV_8U, depth == CV_16U ? 1.0 / 256.0 : 255.0);
    }
    return true;
}

void copy_pixels(const cv::Mat& grey, std::vector<std::uint8_t>& pixels) {
    const auto w = static_cast<std::size_t>(grey.cols);
    const auto h = static_cast<std::size_t>(grey.rows);
    pixels.resize(w * h);
    if (grey.isContinuous()) {
        std::memcpy(pixels.data(), grey.data, w * h);
        return;
    }
    for (std::size_t y = 0; y < h; ++y) {
        std::memcpy(pixels.data() + y * w, grey.ptr<std::uint8_t>(static_cast<int>(y)), w);
    }
}

bool same_time(double a, double b) {
    return std::fabs(a - b) <= 1e-6 + 1e-9 * std::max(std::fabs(a), std::fabs(b));
}

std::string number_text(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

}  // namespace

struct DatasetReader::Impl {
    std::string path;
    std::string odometry_path;
    bool video = false;
    std::vector<OdometryRow> odometry;
    std::vector<Pose> groundtruth;
    std::vector<CompassRow> compass;  // compass.csv, one row per frame (empty: none)
    std::vector<std::size_t> gaps;    // odometry_gaps.csv
    std::vector<std::string> frames;  // image paths (directory datasets)
    int width = 0;
    int height = 0;
    std::size_t pos = 0;
    bool end_checked = false;

    cv::VideoCapture capture;
    cv::Mat decoded;  // reused decode buffers
    cv::Mat scratch;
    cv::Mat grey;
    cv::Mat first;  // frame 0, decoded by open()
    bool first_valid = false;

    bool open_directory(std::string& error);
    bool open_video(std::string& error);
    bool load_groundtruth(const std::string& gt_path, std::string& error);
    bool load_compass(const std::string& compass_path, std::string& error);
    // A file with one row per frame: as many rows as the odometry, at its times.
    template <typename Row>
    bool rows_match_odometry(const std::string& file, const std::vector<Row>& rows, std::string& error) const;
    bool read_image(std::size_t i, cv::Mat& out, std::string& error);
    bool read_video_frame(cv::Mat& out, std::string& error);
    bool start_video(std::string& error);
    std::size_t count_video_frames() const;
};

std::size_t DatasetReader::Impl::count_video_frames() const {
    cv::VideoCapture counter;
    std::size_t n = 0;
    try {
        const std::string backend = capture.getBackendName();
        const int api = backend == "FFMPEG"      ? cv::CAP_FFMPEG
                        : backend == "GSTREAMER" ? cv::CAP_GSTREAMER
                                                 : cv::CAP_OPENCV_MJPEG;
        if (!counter.open(path, api)) return 0;
        while (counter.grab()) ++n;
    } catch (const std::exception&) {
        // Count what could be read.
    }
    return n;
}

template <typename Row>
bool DatasetReader::Impl::rows_match_odometry(const std::string& file, const std::vector<Row>& rows,
                                              std::string& error) const {
    if (rows.size() != odometry.size()) {
        error = file + ": " + std::to_string(rows.size()) + " rows but " + odometry_path + " has " +
                std::to_string(odometry.size());
        return false;
    }
    for (std::size_t i = 0; i < odometry.size(); ++i) {
        if (!same_time(rows[i].t, odometry[i].t)) {
            error = file + ":" + std::to_string(i + 2) + ": t " + number_text(rows[i].t) +
                    " differs from the odometry's t " + number_text(odometry[i].t) + " for frame " + std::to_string(i);
            return false;
        }
    }
    return true;
}

bool DatasetReader::Impl::load_groundtruth(const std::string& gt_path, std::string& error) {
    return read_groundtruth_csv(gt_path, groundtruth, error) && rows_match_odometry(gt_path, groundtruth, error);
}

bool DatasetReader::Impl::load_compass(const std::string& compass_path, std::string& error) {
    return read_compass_csv(compass_path, compass, error) && rows_match_odometry(compass_path, compass, error);
}

bool DatasetReader::Impl::read_image(std::size_t i, cv::Mat& out, std::string& error) {
    const std::string& file = frames[i];
    try {
        decoded = cv::imread(file, cv::IMREAD_GRAYSCALE);
    } catch (const std::exception& e) {
        error = file + ": cannot decode image: " + e.what();
        return false;
    }
    if (decoded.empty()) {
        std::error_code ec;
        error = file + (fs::exists(file, ec) ? ": unreadable or corrupt image" : ": missing frame");
        return false;
    }
    if (!to_grey8(decoded, out, scratch)) {
        error = file + ": unsupported image type";
        return false;
    }
    return true;
}

bool DatasetReader::Impl::read_video_frame(cv::Mat& out, std::string& error) {
    bool ok = false;
    try {
        ok = capture.read(decoded);
    } catch (const std::exception& e) {
        error = path + ": cannot decode frame " + std::to_string(pos) + ": " + e.what();
        return false;
    }
    if (!ok || decoded.empty()) {
        error = path + ": the video ended after " + std::to_string(pos) + " frames but " +
                odometry_path + " has " + std::to_string(odometry.size()) + " rows";
        return false;
    }
    if (!to_grey8(decoded, out, scratch)) {
        error = path + ": frame " + std::to_string(pos) + ": unsupported image type";
        return false;
    }
    return true;
}

bool DatasetReader::Impl::open_directory(std::string& error) {
    const fs::path dir(path);
    odometry_path = (dir / "odometry.csv").string();
    std::error_code ec;
    if (!fs::is_regular_file(odometry_path, ec)) {
        error = path + ": not a dataset: no odometry.csv";
        return false;
    }
    if (!read_odometry_csv(odometry_path, odometry, error)) return false;
    if (odometry.empty()) {
        error = odometry_path + ": no rows (a dataset needs at least one frame)";
        return false;
    }
    const fs::path frames_dir = dir / "frames";
    if (!fs::is_directory(frames_dir, ec)) {
        error = path + ": not a dataset: no frames/ directory";
        return false;
    }

    // List the frame files.
    const std::size_t n = odometry.size();
    frames.assign(n, std::string());
    std::vector<std::string> extra;  // frames beyond the odometry rows
    std::string any_ext;
    fs::directory_iterator it(frames_dir, ec);
    if (ec) {
        error = frames_dir.string() + ": cannot list: " + ec.message();
        return false;
    }
    for (; it != fs::directory_iterator(); it.increment(ec)) {
        const fs::path& p = it->path();
        const std::string name = p.filename().string();
        if (name.empty() || name.front() == '.') continue;
        std::error_code type_ec;
        if (!it->is_regular_file(type_ec)) continue;  // follows symlinks
        if (!is_frame_extension(p.extension().string())) continue;
        const std::optional<std::size_t> index = parse_frame_stem(p.stem().string());
        if (!index) {
            error = p.string() + ": not a frame file name (expected six digits, e.g. 000000" +
                    p.extension().string() + ")";
            return false;
        }
        if (any_ext.empty()) any_ext = p.extension().string();
        if (*index >= n) {
            extra.push_back(p.string());
            continue;
        }
        if (!frames[*index].empty()) {
            error = frames[*index] + " and " + p.string() + ": two files for frame " +
                    std::to_string(*index);
            return false;
        }
        frames[*index] = p.string();
    }
    if (ec) {
        error = frames_dir.string() + ": cannot list: " + ec.message();
        return false;
    }
    if (any_ext.empty()) any_ext = ".png";
    for (std::size_t i = 0; i < n; ++i) {
        if (frames[i].empty()) {
            // Name the missing file with the extension of its neighbours.
            std::string ext = any_ext;
            if (i > 0) ext = fs::path(frames[i - 1]).extension().string();
            error = (frames_dir / (frame_stem(i) + ext)).string() +
                    ": missing frame (frames must be numbered 0.." + std::to_string(n - 1) +
                    " without gaps, one per row of " + odometry_path + ")";
            return false;
        }
    }
    if (!extra.empty()) {
        std::sort(extra.begin(), extra.end());
        error = path + ": " + std::to_string(n + extra.size()) + " frames but " + odometry_path +
                " has " + std::to_string(n) + " rows (" + extra.front() +
                " has no odometry row)";
        return false;
    }

    const std::string gt = (dir / "groundtruth.csv").string();
    if (fs::exists(gt, ec) && !load_groundtruth(gt, error)) return false;
    const std::string compass_path = (dir / "compass.csv").string();
    if (fs::exists(compass_path, ec) && !load_compass(compass_path, error)) return false;
    const std::string gaps_path = (dir / "odometry_gaps.csv").string();
    if (fs::exists(gaps_path, ec) && !read_odometry_gaps_csv(gaps_path, n, gaps, error)) return false;

    if (!read_image(0, first, error)) return false;
    width = first.cols;
    height = first.rows;
    first_valid = true;
    return true;
}

bool DatasetReader::Impl::start_video(std::string& error) {
    bool opened = false;
    try {
        // File backends only (CAP_ANY would also probe cameras): FFmpeg first,
        // it reads the common containers and gives exact frame counts; then
        // GStreamer and OpenCV's own MJPEG reader.
        for (const int api : {cv::CAP_FFMPEG, cv::CAP_GSTREAMER, cv::CAP_OPENCV_MJPEG}) {
            if (capture.open(path, api)) {
                opened = true;
                break;
            }
        }
    } catch (const std::exception& e) {
        error = path + ": cannot open video: " + e.what();
        return false;
    }
    if (!opened || !capture.isOpened()) {
        error = path + ": cannot open video (not a readable video file)";
        return false;
    }
    pos = 0;
    end_checked = false;
    if (!read_video_frame(first, error)) return false;
    // The capture reuses its buffer for the next frame: keep frame 0 apart.
    if (first.data == decoded.data) first = first.clone();
    if (width != 0 && (first.cols != width || first.rows != height)) {
        error = path + ": frame 0 is now " + size_text(first.cols, first.rows) + ", was " +
                size_text(width, height);
        return false;
    }
    width = first.cols;
    height = first.rows;
    first_valid = true;
    return true;
}

bool DatasetReader::Impl::open_video(std::string& error) {
    const fs::path file(path);
    const fs::path beside = fs::path(file).replace_extension(".csv");
    const fs::path dir = file.has_parent_path() ? file.parent_path() : fs::path(".");
    const fs::path fallback = dir / "odometry.csv";
    std::error_code ec;
    bool use_dir_files = false;
    if (fs::is_regular_file(beside, ec) && beside != file) {
        odometry_path = beside.string();
    } else if (fs::is_regular_file(fallback, ec)) {
        odometry_path = fallback.string();
        use_dir_files = true;
    } else {
        error = path + ": no odometry: neither " + beside.string() + " nor " + fallback.string() +
                " exists";
        return false;
    }
    if (!read_odometry_csv(odometry_path, odometry, error)) return false;
    if (odometry.empty()) {
        error = odometry_path + ": no rows (a dataset needs at least one frame)";
        return false;
    }
    const fs::path gt = dir / "groundtruth.csv";
    if (use_dir_files && fs::exists(gt, ec) && !load_groundtruth(gt.string(), error)) return false;
    const fs::path compass_path = dir / "compass.csv";
    if (use_dir_files && fs::exists(compass_path, ec) && !load_compass(compass_path.string(), error)) return false;

    if (!start_video(error)) return false;
    // The container's frame count is only an estimate for some formats: when
    // it disagrees with the odometry, count the frames for certain.
    const double estimate = capture.get(cv::CAP_PROP_FRAME_COUNT);
    if (estimate > 0 && static_cast<std::size_t>(std::llround(estimate)) != odometry.size()) {
        const std::size_t count = count_video_frames();
        if (count != odometry.size()) {
            error = path + ": " + std::to_string(count) + " frames but " + odometry_path +
                    " has " + std::to_string(odometry.size()) + " rows";
            return false;
        }
    }
    return true;
}

DatasetReader::DatasetReader() = default;
DatasetReader::~DatasetReader() = default;
DatasetReader::DatasetReader(DatasetReader&&) noexcept = default;
DatasetReader& DatasetReader::operator=(DatasetReader&&) noexcept = default;

bool DatasetReader::open(const std::string& path, std::string& error) {
    auto impl = std::make_unique<Impl>();
    impl->path = path;
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    bool ok = false;
    if (fs::is_directory(st)) {
        ok = impl->open_directory(error);
    } else if (fs::is_regular_file(st)) {
        impl->video = true;
        ok = impl->open_video(error);
    } else {
        error = path + ": no such dataset directory or video file";
    }
    if (!ok) {
        impl_.reset();
        return false;
    }
    impl_ = std::move(impl);
    return true;
}

bool DatasetReader::next(Frame& out, std::string& error) {
    error.clear();
    if (!impl_) {
        error = "DatasetReader::next: no dataset is open";
        return false;
    }
    Impl& d = *impl_;
    const std::size_t n = d.odometry.size();
    if (d.pos >= n) {
        if (d.video && !d.end_checked) {
            d.end_checked = true;
            if (d.capture.grab()) {
                error = d.path + ": the video has more frames than the " + std::to_string(n) +
                        " rows of " + d.odometry_path;
                return false;
            }
        }
        return false;
    }
    const cv::Mat* image = nullptr;
    if (d.pos == 0 && d.first_valid) {
        image = &d.first;
        if (d.video) d.first_valid = false;  // the capture has moved on
    } else {
        const bool ok = d.video ? d.read_video_frame(d.grey, error) : d.read_image(d.pos, d.grey, error);
        if (!ok) return false;
        image = &d.grey;
        if (image->cols != d.width || image->rows != d.height) {
            const std::string what = d.video ? d.path + ": frame " + std::to_string(d.pos)
                                             : d.frames[d.pos];
            const std::string first = d.video ? "frame 0" : "the first frame " + d.frames[0];
            error = what + ": size " + size_text(image->cols, image->rows) + " differs from " +
                    first + "'s " + size_text(d.width, d.height);
            return false;
        }
    }
    copy_pixels(*image, out.pixels);
    const OdometryRow& row = d.odometry[d.pos];
    out.index = d.pos;
    out.t = row.t;
    out.vtrans = row.vtrans;
    out.vrot = row.vrot;
    out.compass = d.compass.empty() ? std::numeric_limits<double>::quiet_NaN() : d.compass[d.pos].heading;
    out.odometry_gap = std::binary_search(d.gaps.begin(), d.gaps.end(), d.pos);
    out.width = d.width;
    out.height = d.height;
    ++d.pos;
    return true;
}

bool DatasetReader::rewind(std::string& error) {
    if (!impl_) {
        error = "DatasetReader::rewind: no dataset is open";
        return false;
    }
    if (!impl_->video) {
        impl_->pos = 0;
        return true;
    }
    impl_->capture.release();
    return impl_->start_video(error);
}

bool DatasetReader::is_open() const { return impl_ != nullptr; }
bool DatasetReader::is_video() const { return impl_ && impl_->video; }
std::size_t DatasetReader::size() const { return impl_ ? impl_->odometry.size() : 0; }
std::size_t DatasetReader::position() const { return impl_ ? impl_->pos : 0; }
int DatasetReader::width() const { return impl_ ? impl_->width : 0; }
int DatasetReader::height() const { return impl_ ? impl_->height : 0; }

const std::string& DatasetReader::path() const {
    static const std::string empty;
    return impl_ ? impl_->path : empty;
}
const std::string& DatasetReader::odometry_path() const {
    static const std::string empty;
    return impl_ ? impl_->odometry_path : empty;
}
const std::vector<OdometryRow>& DatasetReader::odometry() const {
    static const std::vector<OdometryRow> empty;
    return impl_ ? impl_->odometry : empty;
}
bool DatasetReader::has_groundtruth() const { return impl_ && !impl_->groundtruth.empty(); }
const std::vector<Pose>& DatasetReader::groundtruth() const {
    static const std::vector<Pose> empty;
    return impl_ ? impl_->groundtruth : empty;
}
std::string DatasetReader::frame_path(std::size_t i) const {
    if (!impl_ || impl_->video || i >= impl_->frames.size()) return {};
    return impl_->frames[i];
}

const std::vector<std::size_t>& DatasetReader::odometry_gaps() const {
    static const std::vector<std::size_t> empty;
    return impl_ ? impl_->gaps : empty;
}

bool read_odometry_gaps_csv(const std::string& path, std::size_t frames, std::vector<std::size_t>& gaps,
                            std::string& error) {
    std::vector<double> v;
    if (!read_number_csv(path, "frame", 1, v, error)) return false;
    gaps.clear();
    for (std::size_t i = 0; i < v.size(); ++i) {
        const std::string where = path + ":" + std::to_string(i + 2) + ": ";
        // Frame 0 has no previous frame: its motion is never used.
        if (v[i] != std::floor(v[i]) || v[i] < 1.0 || v[i] >= static_cast<double>(frames)) {
            error = where + "frame " + number_text(v[i]) + " is not a frame number 1.." + std::to_string(frames - 1);
            return false;
        }
        const auto frame = static_cast<std::size_t>(v[i]);
        if (!gaps.empty() && frame <= gaps.back()) {
            error = where + "frame " + std::to_string(frame) + " does not follow frame " + std::to_string(gaps.back());
            return false;
        }
        gaps.push_back(frame);
    }
    return true;
}

bool read_groundtruth(const std::string& path, std::vector<Pose>& out, std::string& error) {
    std::error_code ec;
    const std::string file =
        fs::is_directory(path, ec) ? (fs::path(path) / "groundtruth.csv").string() : path;
    return read_groundtruth_csv(file, out, error);
}

}  // namespace ratslam::io
