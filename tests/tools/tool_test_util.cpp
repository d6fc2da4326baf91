#include "tool_test_util.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

namespace ratslam::tools_test {

RunResult run_ratslam(const std::vector<std::string>& args, const fs::path& capture_dir) {
    RunResult r;
    fs::create_directories(capture_dir);
    static int counter = 0;
    ++counter;
    const fs::path out_file = capture_dir / ("run" + std::to_string(counter) + ".stdout");
    const fs::path err_file = capture_dir / ("run" + std::to_string(counter) + ".stderr");

    std::vector<std::string> argv_storage;
    argv_storage.emplace_back(RATSLAM_EXE);
    argv_storage.insert(argv_storage.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& a : argv_storage) argv.push_back(a.data());
    argv.push_back(nullptr);

    std::fflush(stdout);
    std::fflush(stderr);
    const pid_t pid = fork();
    if (pid < 0) {
        ADD_FAILURE() << "fork failed: " << std::strerror(errno);
        return r;
    }
    if (pid == 0) {
        const int out_fd = open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int err_fd = open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int null_fd = open("/dev/null", O_RDONLY);
        if (out_fd < 0 || err_fd < 0 || null_fd < 0) _exit(127);
        dup2(null_fd, STDIN_FILENO);
        dup2(out_fd, STDOUT_FILENO);
        dup2(err_fd, STDERR_FILENO);
        execv(argv[0], argv.data());
        _exit(127);
    }
    int status = 0;
    while (waitpid(pid, &status, 0) < 0) {
        if (errno != EINTR) {
            ADD_FAILURE() << "waitpid failed: " << std::strerror(errno);
            return r;
        }
    }
    if (WIFEXITED(status)) {
        r.code = WEXITSTATUS(status);
    } else if (WIFSIGNALED(status)) {
        r.code = 128 + WTERMSIG(status);
    }
    r.out = read_text(out_file);
    r.err = read_text(err_file);
    return r;
}

TempDir::TempDir() {
    std::string pattern = (fs::temp_directory_path() / "ratslam-tools-test-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) {
        ADD_FAILURE() << "mkdtemp failed: " << std::strerror(errno);
        return;
    }
    path_ = pattern;
}

TempDir::~TempDir() {
    if (path_.empty() || std::getenv("RATSLAM_KEEP_TEST_DIRS") != nullptr) return;
    std::error_code ec;
    fs::remove_all(path_, ec);
}

std::string read_text(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) return {};
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void write_text(const fs::path& file, const std::string& text) {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out << text;
    ASSERT_TRUE(out.good()) << "cannot write " << file;
}

std::vector<std::string> read_lines(const fs::path& file) {
    std::vector<std::string> lines;
    std::istringstream in(read_text(file));
    std::string line;
    while (std::getline(in, line)) lines.push_back(line);
    return lines;
}

nlohmann::json read_json(const fs::path& file) {
    const std::string text = read_text(file);
    if (text.empty()) return nullptr;
    return nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
}

std::vector<std::string> list_tree(const fs::path& dir) {
    std::vector<std::string> names;
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
         it.increment(ec))
        names.push_back(fs::relative(it->path(), dir).string());
    std::sort(names.begin(), names.end());
    return names;
}

fs::path simulate_loop(const fs::path& out, int seed) {
    const RunResult r =
        run_ratslam({"sim", "loop", "--out", out.string(), "--seed", std::to_string(seed)}, out.parent_path() / "logs");
    EXPECT_EQ(r.code, 0) << r.err;
    const fs::path a = out / "A";
    EXPECT_TRUE(fs::is_regular_file(a / "odometry.csv")) << r.err;
    EXPECT_TRUE(fs::is_directory(a / "frames")) << r.err;
    if (r.code != 0) return {};
    return a;
}

std::size_t dataset_frames(const fs::path& dataset) {
    const std::vector<std::string> lines = read_lines(dataset / "odometry.csv");
    return lines.empty() ? 0 : lines.size() - 1;
}

namespace {

std::string frame_name(std::size_t i, const std::string& ext) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%06zu", i);
    return buf + ext;
}

void copy_csv_rows(const fs::path& src, const fs::path& dst, std::size_t first, std::size_t count) {
    const std::vector<std::string> lines = read_lines(src);
    ASSERT_GE(lines.size(), first + count + 1) << src;
    std::string text = lines[0] + "\n";
    for (std::size_t i = first; i < first + count; ++i) text += lines[i + 1] + "\n";
    write_text(dst, text);
}

}  // namespace

void copy_dataset_range(const fs::path& src, const fs::path& dst, std::size_t first, std::size_t count) {
    fs::create_directories(dst / "frames");
    for (std::size_t i = 0; i < count; ++i) {
        bool copied = false;
        for (const char* ext : {".pgm", ".png"}) {
            const fs::path from = src / "frames" / frame_name(first + i, ext);
            if (fs::exists(from)) {
                fs::copy_file(from, dst / "frames" / frame_name(i, ext));
                copied = true;
                break;
            }
        }
        ASSERT_TRUE(copied) << "no frame " << first + i << " in " << src;
    }
    copy_csv_rows(src / "odometry.csv", dst / "odometry.csv", first, count);
    if (fs::exists(src / "groundtruth.csv"))
        copy_csv_rows(src / "groundtruth.csv", dst / "groundtruth.csv", first, count);
    if (fs::exists(src / "compass.csv")) copy_csv_rows(src / "compass.csv", dst / "compass.csv", first, count);
    if (fs::exists(src / "config.ini")) fs::copy_file(src / "config.ini", dst / "config.ini");
}

void append_standing(const fs::path& dataset, std::size_t frames, double dt) {
    const std::size_t last = dataset_frames(dataset) - 1;
    const fs::path image = dataset / "frames" / frame_name(last, ".pgm");
    ASSERT_TRUE(fs::exists(image)) << image;
    // The last row of a CSV file, split into its first field (t) and the rest.
    auto last_row = [](const fs::path& csv, double& t, std::string& rest) {
        const std::vector<std::string> lines = read_lines(csv);
        const std::string& row = lines.back();
        t = std::stod(row.substr(0, row.find(',')));
        rest = row.substr(row.find(','));
    };
    double t0 = 0.0;
    std::string rest;
    last_row(dataset / "odometry.csv", t0, rest);
    std::string odometry = read_text(dataset / "odometry.csv");
    char buf[64];
    for (std::size_t k = 1; k <= frames; ++k) {
        fs::copy_file(image, dataset / "frames" / frame_name(last + k, ".pgm"));
        std::snprintf(buf, sizeof buf, "%.17g,0,0\n", t0 + dt * static_cast<double>(k));
        odometry += buf;
    }
    write_text(dataset / "odometry.csv", odometry);
    for (const char* name : {"groundtruth.csv", "compass.csv"}) {
        if (!fs::exists(dataset / name)) continue;
        double t = 0.0;
        last_row(dataset / name, t, rest);
        std::string text = read_text(dataset / name);
        for (std::size_t k = 1; k <= frames; ++k) {
            std::snprintf(buf, sizeof buf, "%.17g", t0 + dt * static_cast<double>(k));
            text += buf + rest + "\n";
        }
        write_text(dataset / name, text);
    }
}

void write_pgm(const fs::path& file, int width, int height, const std::vector<unsigned char>& pixels) {
    std::string text = "P5\n" + std::to_string(width) + " " + std::to_string(height) + "\n255\n";
    text.append(reinterpret_cast<const char*>(pixels.data()), pixels.size());
    write_text(file, text);
}

void write_tiny_dataset(const fs::path& dst, std::size_t frames) {
    constexpr int kW = 64, kH = 48;
    fs::create_directories(dst / "frames");
    std::string odo = "t,vtrans,vrot\n", gt = "t,x,y,th\n";
    double x = 0, y = 0, th = 0;
    for (std::size_t i = 0; i < frames; ++i) {
        std::vector<unsigned char> px(kW * kH);
        for (int r = 0; r < kH; ++r)
            for (int c = 0; c < kW; ++c)
                px[static_cast<std::size_t>(r * kW + c)] = static_cast<unsigned char>(
                    (c * 7 + r * 13 + static_cast<int>(i) * 5 + ((c * r) % 17) * 3) & 0xff);
        write_pgm(dst / "frames" / frame_name(i, ".pgm"), kW, kH, px);
        const double t = 0.1 * static_cast<double>(i), v = i == 0 ? 0.0 : 0.5, w = i == 0 ? 0.0 : 0.1;
        x += v * 0.1 * std::cos(th);
        y += v * 0.1 * std::sin(th);
        th += w * 0.1;
        char buf[160];
        std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g\n", t, v, w);
        odo += buf;
        std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g\n", t, x, y, th);
        gt += buf;
    }
    write_text(dst / "odometry.csv", odo);
    write_text(dst / "groundtruth.csv", gt);
    write_text(dst / "config.ini",
               "[ratslam]\n"
               "image_crop_x_min=0\n"
               "image_crop_x_max=64\n"
               "image_crop_y_min=0\n"
               "image_crop_y_max=48\n"
               "template_x_size=32\n"
               "template_y_size=12\n"
               "vt_shift_match=4\n"
               "vt_step_match=1\n"
               "vt_match_threshold=0.06\n"
               "pc_dim_xy=30\n"
               "exp_loops=20\n");
}

std::pair<double, double> truth_position(const fs::path& dataset, double t) {
    double best_dt = 1e300, x = 0, y = 0;
    const std::vector<std::string> lines = read_lines(dataset / "groundtruth.csv");
    for (std::size_t i = 1; i < lines.size(); ++i) {
        double rt = 0, rx = 0, ry = 0;
        if (std::sscanf(lines[i].c_str(), "%lf,%lf,%lf", &rt, &rx, &ry) != 3) continue;
        if (std::fabs(rt - t) < best_dt) best_dt = std::fabs(rt - t), x = rx, y = ry;
    }
    return {x, y};
}

nlohmann::json experience_eval(const fs::path& work, const std::vector<std::string>& args, const std::string& name) {
    std::vector<std::string> all = {"eval"};
    all.insert(all.end(), args.begin(), args.end());
    all.insert(all.end(), {"--json", (work / (name + ".json")).string()});
    const RunResult r = run_ratslam(all, work / "logs");
    EXPECT_EQ(r.code, 0) << r.err;
    return read_json(work / (name + ".json")).at("experience_map");
}

double map_rmse(const nlohmann::json& experience_map) {
    return experience_map.at("ate_se2").at("rmse").get<double>();
}

double trajectory_ate(const fs::path& work, const fs::path& result, const fs::path& dataset, const std::string& name) {
    const fs::path json = work / (name + ".json");
    const RunResult r =
        run_ratslam({"eval", result.string(), "--truth", dataset.string(), "--json", json.string()}, work / "logs");
    EXPECT_EQ(r.code, 0) << r.err;
    return read_json(json).at("map").at("ate_se2").at("rmse").get<double>();
}

double part_rmse(const nlohmann::json& experience_map, int robot) {
    for (const auto& r : experience_map.at("robots"))
        if (r.at("robot").get<int>() == robot) return r.at("rmse_own_alignment").get<double>();
    return -1.0;
}

std::vector<Row> csv_rows(const fs::path& file) {
    std::vector<Row> rows;
    const std::vector<std::string> lines = read_lines(file);
    for (std::size_t i = 1; i < lines.size(); ++i) {
        Row r;
        std::size_t start = 0;
        for (;;) {
            const std::size_t comma = lines[i].find(',', start);
            r.cells.push_back(lines[i].substr(start, comma - start));
            if (comma == std::string::npos) break;
            start = comma + 1;
        }
        rows.push_back(r);
    }
    return rows;
}

}  // namespace ratslam::tools_test
