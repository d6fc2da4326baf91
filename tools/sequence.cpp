// `ratslam sequence`: the "video sharing" approach of the thesis (section 3.3.1):
// one dataset made of several robots' recordings (or parts of them) played one
// after another, so that one RatSLAM run maps them all. A recording that appears
// again is a "virtual turn": the same video replayed, costing no recording time.
#include "sequence.hpp"

#include <stdlib.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "cli_args.hpp"
#include "ratslam_io/dataset.hpp"
#include "ratslam_io/files.hpp"

namespace ratslam::tools {

namespace {

namespace fs = std::filesystem;

struct Segment {
    std::string spec;     // as given
    std::string dataset;  // path
    std::size_t first = 0, end = static_cast<std::size_t>(-1);  // frames [first, end), clipped to the dataset
    bool whole = true;
};

// DATASET or DATASET@FIRST:END (frames, half-open; END may be omitted).
bool parse_segment(const std::string& spec, Segment& s, std::string& error) {
    s = Segment{};
    s.spec = spec;
    const std::size_t at = spec.rfind('@');
    s.dataset = spec.substr(0, at);
    if (at == std::string::npos) return true;
    s.whole = false;
    const std::string range = spec.substr(at + 1);
    const std::size_t colon = range.find(':');
    const std::string first = range.substr(0, colon);
    unsigned long long number = 0;
    if (colon == std::string::npos || !parse_count(first, number)) {
        error = "segment '" + spec + "': expected DATASET@FIRST:END (frame numbers)";
        return false;
    }
    s.first = static_cast<std::size_t>(number);
    const std::string end = range.substr(colon + 1);
    if (end.empty()) return true;
    if (!parse_count(end, number)) {
        error = "segment '" + spec + "': END is not a frame number";
        return false;
    }
    s.end = static_cast<std::size_t>(number);
    return true;
}

std::string number(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

void usage(std::FILE* f) {
    std::fputs(
        "usage: ratslam sequence SEGMENT [SEGMENT...] --out DIR\n"
        "  SEGMENT   DATASET or DATASET@FIRST:END (frames FIRST..END-1; END may be left out)\n"
        "  Writes one dataset that plays the segments one after another (thesis section\n"
        "  3.3.1, video sharing). Times are shifted to one continuous timeline; each later\n"
        "  segment starts one frame interval after the previous one ended. The motion across\n"
        "  that joint is not known: odometry_gaps.csv lists it, and replay loses track there\n"
        "  unless the view goes on (a segment that takes up its recording where the previous\n"
        "  one stopped, DATASET@0:300 DATASET@300:, keeps its motion). A segment given again\n"
        "  is a virtual turn: replayed, with no recording time. sequence.csv lists the\n"
        "  segments and the recording time each approach needs.\n",
        f);
}

// Builds the sequence into `dir` (a fresh directory). False with `error` set.
bool build(const std::vector<Segment>& segments, const fs::path& dir, SequenceReport& report, std::string& error) {
    std::string odometry = "t,vtrans,vrot\n", truth = "t,x,y,th\n", gaps = "frame\n", table =
        "segment,dataset,first,end,out_first,frames,recording_s,virtual\n";
    bool all_truth = true;
    std::size_t out_index = 0;
    double t_offset = 0.0, last_t = 0.0, last_dt = 0.1;
    std::string extension;
    std::error_code ec;
    fs::create_directories(dir / "frames", ec);
    if (ec) {
        error = (dir / "frames").string() + ": " + ec.message();
        return false;
    }
    for (std::size_t k = 0; k < segments.size(); ++k) {
        const Segment& s = segments[k];
        io::DatasetReader reader;
        if (!reader.open(s.dataset, error)) return false;
        if (reader.is_video()) {
            error = s.dataset + ": sequence takes dataset directories, not videos";
            return false;
        }
        const std::size_t end = std::min(s.end, reader.size());
        if (s.first >= end) {
            error = "segment '" + s.spec + "': no frames (the dataset has " + std::to_string(reader.size()) + ")";
            return false;
        }
        if (k == 0) {
            report.width = reader.width();
            report.height = reader.height();
            const fs::path config = fs::path(s.dataset) / "config.ini";
            if (fs::is_regular_file(config, ec)) fs::copy_file(config, dir / "config.ini", ec);
        } else if (reader.width() != report.width || reader.height() != report.height) {
            error = "segment '" + s.spec + "': frames are " + std::to_string(reader.width()) + "x" +
                    std::to_string(reader.height()) + ", the first segment's " + std::to_string(report.width) + "x" +
                    std::to_string(report.height);
            return false;
        }
        all_truth = all_truth && reader.has_groundtruth();
        const auto& rows = reader.odometry();
        // A segment that takes up its recording where the previous one left
        // off keeps the motion and the time between them; after any other
        // joint the motion is not known (a gap in the odometry: the robot
        // "jumps" to another recording or place) and the first frame follows
        // the previous segment's last by one frame interval.
        const bool continues = k > 0 && fs::equivalent(segments[k - 1].dataset, s.dataset, ec) &&
                               segments[k - 1].end == s.first;
        if (k > 0 && !continues) {
            t_offset = last_t + last_dt - rows[s.first].t;
            gaps += std::to_string(out_index) + "\n";
        }
        bool is_virtual = false;
        for (std::size_t j = 0; j < k; ++j) {
            const Segment& o = segments[j];
            is_virtual = is_virtual || (fs::equivalent(o.dataset, s.dataset, ec) && o.first == s.first &&
                                        std::min(o.end, reader.size()) == end);
        }
        const double recording = rows[end - 1].t - rows[s.first].t;
        table += std::to_string(k) + "," + s.dataset + "," + std::to_string(s.first) + "," + std::to_string(end) + "," +
                 std::to_string(out_index) + "," + std::to_string(end - s.first) + "," +
                 number(is_virtual ? 0.0 : recording) + "," + (is_virtual ? "1" : "0") + "\n";
        report.played_s += recording;
        if (!is_virtual) report.recording_s += recording;
        for (std::size_t i = s.first; i < end; ++i, ++out_index) {
            const fs::path src = reader.frame_path(i);
            if (extension.empty()) extension = src.extension().string();
            char stem[32];
            std::snprintf(stem, sizeof stem, "%06zu", out_index);
            const fs::path dst = dir / "frames" / (stem + src.extension().string());
            fs::create_hard_link(src, dst, ec);
            if (ec) fs::copy_file(src, dst, ec);
            if (ec) {
                error = dst.string() + ": " + ec.message();
                return false;
            }
            const bool joint = i == s.first && !continues;  // the motion into it is not known
            odometry += number(rows[i].t + t_offset) + "," + (joint ? "0" : number(rows[i].vtrans)) + "," +
                        (joint ? "0" : number(rows[i].vrot)) + "\n";
            if (all_truth) {
                const io::Pose& g = reader.groundtruth()[i];
                truth += number(g.t + t_offset) + "," + number(g.x) + "," + number(g.y) + "," + number(g.th) + "\n";
            }
            if (i > s.first) last_dt = rows[i].t - rows[i - 1].t;
            last_t = rows[i].t + t_offset;
        }
        report.segments.push_back(
            SequenceReport::Row{s.spec, end - s.first, is_virtual ? 0.0 : recording, is_virtual, k > 0 && !continues});
    }
    report.frames = out_index;
    if (!io::write_file_atomic((dir / "odometry.csv").string(), odometry, error)) return false;
    if (all_truth && !io::write_file_atomic((dir / "groundtruth.csv").string(), truth, error)) return false;
    if (!io::write_file_atomic((dir / "odometry_gaps.csv").string(), gaps, error)) return false;
    if (!io::write_file_atomic((dir / "sequence.csv").string(), table, error)) return false;
    return true;
}

}  // namespace

int sequence_main(int argc, char** argv) {
    std::vector<Segment> segments;
    std::string out, error;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "-h" || a == "--help") {
            usage(stdout);
            return 0;
        } else if (a == "--out") {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "ratslam sequence: --out needs a value\n");
                return 2;
            }
            out = argv[++i];
        } else if (!a.empty() && a[0] == '-') {
            std::fprintf(stderr, "ratslam sequence: unknown option '%s'\n", a.c_str());
            usage(stderr);
            return 2;
        } else {
            Segment s;
            if (!parse_segment(a, s, error)) {
                std::fprintf(stderr, "ratslam sequence: %s\n", error.c_str());
                return 2;
            }
            segments.push_back(s);
        }
    }
    if (segments.empty() || out.empty()) {
        usage(stderr);
        return 2;
    }
    SequenceReport report;
    if (!write_sequence(segments.size(), [&](std::size_t k) { return segments[k].spec; }, out, report, error)) {
        std::fprintf(stderr, "ratslam sequence: %s\n", error.c_str());
        return 1;
    }
    std::printf("%-40s %8s %14s\n", "segment", "frames", "recording (s)");
    for (const SequenceReport::Row& r : report.segments)
        std::printf("%-40s %8zu %14.1f%s%s\n", r.spec.c_str(), r.frames, r.recording_s,
                    r.is_virtual ? "  (virtual turn)" : "", r.after_gap ? "  (after an odometry gap)" : "");
    std::printf("played %.1f s of video from %.1f s of recording; %zu frames in %s\n", report.played_s,
                report.recording_s, report.frames, out.c_str());
    return 0;
}

bool write_sequence(std::size_t count, const std::function<std::string(std::size_t)>& spec_of, const std::string& out,
                    SequenceReport& report, std::string& error) {
    std::vector<Segment> segments(count);
    for (std::size_t k = 0; k < count; ++k)
        if (!parse_segment(spec_of(k), segments[k], error)) return false;
    // Build beside the target, then move it into place: never a half-written dataset.
    const fs::path target(out);
    std::error_code ec;
    if (fs::exists(target, ec) && !fs::is_regular_file(target / "sequence.csv", ec) && !fs::is_empty(target, ec)) {
        error = out + ": exists and is not a sequence made by this command; not replacing it";
        return false;
    }
    const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
    if (!io::make_directories(parent.string(), error)) return false;
    std::string name(".");  // appended, not "." + ...: GCC 12 warns falsely (-Wrestrict) on that
    name.append(target.filename().string()).append(".tmp-XXXXXX");
    std::string tmpl = (parent / name).string();
    if (mkdtemp(tmpl.data()) == nullptr) {
        error = tmpl + ": cannot create a temporary directory";
        return false;
    }
    const fs::path tmp(tmpl);
    report = SequenceReport{};
    if (!build(segments, tmp, report, error)) {
        fs::remove_all(tmp, ec);
        return false;
    }
    fs::remove_all(target, ec);
    fs::rename(tmp, target, ec);
    if (ec) {
        error = out + ": " + ec.message();
        fs::remove_all(tmp, ec);
        return false;
    }
    return true;
}

}  // namespace ratslam::tools
