#include "snapshots.hpp"

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <string_view>
#include <system_error>

#include "ratslam/map_file.hpp"
#include "ratslam_io/files.hpp"

namespace ratslam::daemon {
namespace {

constexpr std::string_view kPrefix = "map-", kSuffix = ".rsm";

std::string join(const std::string& dir, const std::string& name) { return dir + "/" + name; }

const std::uint8_t* bytes_of(const std::string& s) { return reinterpret_cast<const std::uint8_t*>(s.data()); }

// Renames a damaged snapshot out of the way, so it is kept for a post-mortem
// but never looked at again.
bool set_aside(const std::string& dir, const std::string& name, std::string& error) {
    std::error_code ec;
    std::filesystem::rename(join(dir, name), join(dir, name + ".corrupt"), ec);
    if (ec) error = join(dir, name) + ": cannot rename aside: " + ec.message();
    return !ec;
}

}  // namespace

std::string snapshot_name(std::uint64_t frames) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "map-%06" PRIu64 ".rsm", frames);
    return buf;
}

bool parse_snapshot_name(const std::string& name, std::uint64_t& frames) {
    if (name.size() <= kPrefix.size() + kSuffix.size() || !name.starts_with(kPrefix) || !name.ends_with(kSuffix))
        return false;
    const std::string digits = name.substr(kPrefix.size(), name.size() - kPrefix.size() - kSuffix.size());
    if (digits.size() > 19 || !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
        return false;
    frames = std::stoull(digits);
    return true;
}

namespace {

// The names of the regular files in `dir` ({} if it cannot be read).
std::vector<std::string> list_files(const std::string& dir) {
    std::vector<std::string> names;
    std::error_code ec;
    // increment(ec), not a range-for: that would throw on an I/O error.
    for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
        if (it->is_regular_file(ec)) names.push_back(it->path().filename().string());
    return names;
}

}  // namespace

std::vector<std::string> list_snapshots(const std::string& dir) {
    std::vector<std::pair<std::uint64_t, std::string>> found;
    for (const std::string& name : list_files(dir)) {
        std::uint64_t frames = 0;
        if (parse_snapshot_name(name, frames)) found.emplace_back(frames, name);
    }
    std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    std::vector<std::string> names;
    for (auto& f : found) names.push_back(std::move(f.second));
    return names;
}

int remove_interrupted_writes(const std::string& dir) {
    int removed = 0;
    for (const std::string& name : list_files(dir)) {
        if (!name.starts_with(".map-") || name.find(".rsm.tmp.") == std::string::npos) continue;
        std::error_code ec;
        removed += std::filesystem::remove(join(dir, name), ec) ? 1 : 0;
    }
    return removed;
}

LoadResult load_newest(const std::string& dir, Robot& robot, int width, int height, Loaded& loaded,
                       FleetState& fleet, std::string& error) {
    for (const std::string& name : list_snapshots(dir)) {
        std::string bytes;
        MapInfo info;
        std::string why;
        if (!io::read_file(join(dir, name), bytes, why) || !read_map_info(bytes_of(bytes), bytes.size(), info, why)) {
            if (!set_aside(dir, name, error)) return LoadResult::kFailed;
            loaded.set_aside.push_back(name + " (" + why + ")");
            continue;
        }
        if (!decode_map(bytes_of(bytes), bytes.size(), robot, width, height, why, &fleet)) {
            error = join(dir, name) + ": " + why;
            return LoadResult::kFailed;
        }
        loaded.name = name;
        loaded.frames = info.frames;
        return LoadResult::kLoaded;
    }
    return LoadResult::kNone;
}

bool write_snapshot(const std::string& dir, const Robot& robot, const FleetState& fleet, int width, int height,
                    int keep, std::string& name, std::string& error) {
    const std::vector<std::uint8_t> bytes = encode_map(robot, width, height, &fleet);
    name = snapshot_name(robot.state().frame);
    const std::string_view contents(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    if (!io::write_file_atomic(join(dir, name), contents, error)) return false;
    // Only once the new one is safely in place do the old ones go.
    const std::vector<std::string> all = list_snapshots(dir);
    for (std::size_t i = static_cast<std::size_t>(keep); i < all.size(); ++i) {
        std::error_code ec;
        std::filesystem::remove(join(dir, all[i]), ec);
    }
    return true;
}

}  // namespace ratslam::daemon
