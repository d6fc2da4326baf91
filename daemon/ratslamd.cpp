// ratslamd: the on-robot RatSLAM daemon. One thread, one event loop: poll over
// the frame source, the wheel encoders (GPIO events or a CAN socket), a
// timerfd (status, watchdog, snapshots) and a signalfd (SIGTERM/SIGINT). The
// map is snapshotted to the state directory and restored from there at start,
// so a restart (crash, power loss, update) carries on with the map it had.
#include <poll.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <cerrno>
#include <cinttypes>
#include <csignal>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <memory>
#include <string>

#include "daemon_config.hpp"
#include "fleet_link.hpp"
#include "frame_loop.hpp"
#include "notify.hpp"
#include "ratslam/engine.hpp"
#include "ratslam/fleet.hpp"
#include "ratslam/params.hpp"
#ifdef RATSLAMD_HOST_SOURCES
#include "ratslam_drivers/playback.hpp"
#endif
#include "ratslam_drivers/v4l2_camera.hpp"
#include "ratslam_io/files.hpp"
#include "snapshots.hpp"

namespace ratslam::daemon {
namespace {

// journald reads a "<N>" prefix on stderr lines as the syslog priority.
void log_line(int priority, const char* format, ...) __attribute__((format(printf, 2, 3)));
void log_line(int priority, const char* format, ...) {
    char line[1024];
    va_list args;
    va_start(args, format);
    std::vsnprintf(line, sizeof line, format, args);
    va_end(args);
    std::fprintf(stderr, "<%d>ratslamd: %s\n", priority, line);
}
constexpr int kError = 3, kWarning = 4, kInfo = 6;

std::int64_t monotonic_ms() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1000 + ts.tv_nsec / 1000000;
}

double monotonic_s() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

// The frame source and, for a recording, its odometry.
struct Source {
    std::unique_ptr<drivers::FrameSource> frames;
#ifdef RATSLAMD_HOST_SOURCES
    drivers::Playback* playback = nullptr;        // when replaying: skip(), odometry()
#else
    void* playback = nullptr;                     // the robot's build replays nothing
#endif
    drivers::V4l2Camera* camera = nullptr;        // when live: stats()
};

// The [daemon] key that says where the source is, for its errors.
const char* source_key(SourceKind kind) {
    switch (kind) {
    case SourceKind::kCamera: return "camera_device";
    case SourceKind::kSim: return "scenario";
    case SourceKind::kDataset: break;
    }
    return "dataset";
}

bool open_source(const DaemonConfig& c, Source& s, std::string& error) {
    if (c.source == SourceKind::kCamera) {
        drivers::V4l2Config v;
        v.device = c.camera_device;
        v.width = c.camera_width;
        v.height = c.camera_height;
        drivers::parse_pixel_format(c.camera_format, v.format);  // checked when the config was read
        auto camera = std::make_unique<drivers::V4l2Camera>(drivers::real_sys(), v);
        if (!camera->open(error)) return false;
        s.camera = camera.get();
        s.frames = std::move(camera);
        return true;
    }
#ifndef RATSLAMD_HOST_SOURCES
    // The robot's build (no OpenCV, no simulator): a camera only.
    error = "this build of ratslamd reads a camera only (source = \"camera\"); recordings and the "
            "simulator are in the host build";
    return false;
#else
    if (c.source == SourceKind::kSim) {
        auto sim = std::make_unique<drivers::SimPlayback>(drivers::real_sys(), c.rate);
        if (!sim->open(c.scenario, c.run, c.seed, error)) return false;
        s.playback = sim.get();
        s.frames = std::move(sim);
        return true;
    }
    auto dataset = std::make_unique<drivers::DatasetPlayback>(drivers::real_sys(), c.rate);
    if (!dataset->open(c.dataset, error)) return false;
    s.playback = dataset.get();
    s.frames = std::move(dataset);
    return true;
#endif
}

// Blocks the stop signals (so only the signalfd sees them) and opens it.
int open_signal_fd() {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGINT);
    if (sigprocmask(SIG_BLOCK, &set, nullptr) != 0) return -1;
    std::signal(SIGPIPE, SIG_IGN);
    return signalfd(-1, &set, SFD_NONBLOCK | SFD_CLOEXEC);
}

int open_tick_timer(double period_s) {
    const int fd = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
    if (fd < 0) return -1;
    const auto ns = static_cast<long long>(period_s * 1e9);
    itimerspec spec{};
    spec.it_interval.tv_sec = static_cast<time_t>(ns / 1000000000LL);
    spec.it_interval.tv_nsec = static_cast<long>(ns % 1000000000LL);
    spec.it_value = spec.it_interval;
    if (timerfd_settime(fd, 0, &spec, nullptr) != 0) {
        close(fd);
        return -1;
    }
    return fd;
}

class Daemon {
public:
    Daemon(const DaemonConfig& config, std::string config_path)
        : c_(config), config_path_(std::move(config_path)) {}
    ~Daemon() {
        if (signal_fd_ >= 0) close(signal_fd_);
        if (timer_fd_ >= 0) close(timer_fd_);
        if (fleet_timer_fd_ >= 0) close(fleet_timer_fd_);
    }
    Daemon(const Daemon&) = delete;
    Daemon& operator=(const Daemon&) = delete;

    // Everything that can fail at start, in order; false = exit non-zero.
    bool start();
    // The event loop; the exit status.
    int run();

private:
    bool open_configured_source(std::string& error);
    bool open_odometry(std::string& error);
    bool open_engine(std::string& error);
    bool open_fleet(std::string& error);
    void on_fleet_timer();
    void log_merges();
    void log_meetings();
    void log_other_geometry();
    bool restore(std::string& error);
    bool resume_recording(std::uint64_t frames, std::string& error);
    void forget_last_frame_time();
    bool open_loop_fds(std::string& error);
    // false = leave the loop (`exit_code_` set)
    bool on_frame_ready();
    void drain_odometry();
    void report_full_arenas();
    void solve_if_at_rest();
    void log_solve(const char* when, const PoseGraphResult& r, double ms);
    void on_tick();
    void send_status();
    bool snapshot(const char* why);
    std::uint64_t dropped() const { return source_.camera ? source_.camera->stats().dropped : 0; }
    std::uint64_t frames() const { return member_->robot().counters().frames; }
    Engine& engine() { return member_->engine(); }

    const DaemonConfig& c_;
    std::string config_path_;
    Notifier notifier_;
    Source source_;
    RobotOdometry robot_odometry_;
    drivers::OdometrySource* wheel_ = nullptr;  // nullptr: visual odometry, no compass
    std::unique_ptr<drivers::CompassOf> recording_compass_;  // a recording's compass with visual odometry
    drivers::GreyFrame frame_;
    // The robot: its engine, and what it shares with peers (with [fleet]
    // disabled it has none, and maps exactly as a lone engine).
    std::unique_ptr<FleetMember> member_;
    std::unique_ptr<FleetLink> fleet_;
    std::unique_ptr<FrameLoop> loop_;
    int signal_fd_ = -1, timer_fd_ = -1, fleet_timer_fd_ = -1;
    bool recording_over_ = false;
    std::size_t merges_logged_ = 0;  // with peers, the daemon stays up to share after a recording ends
    MeetingCounters meetings_logged_;  // as of the last loop closure between the maps logged
    double tick_s_ = 1.0;
    double last_snapshot_s_ = 0.0;
    std::uint64_t frames_at_snapshot_ = 0, frames_at_ping_ = 0;
    std::uint64_t frames_at_start_ = 0;  // the restored snapshot's
    int exit_code_ = 0;
    bool disconnected_ = false;
    bool odometry_failing_ = false;
    CompassWatch compass_watch_;
    bool templates_full_ = false, experiences_full_ = false, links_full_ = false;  // reported once
};

bool Daemon::start() {
    std::string error;
    if (!notifier_.open_from_environment(error) || !io::make_directories(c_.state_directory, error) ||
        !open_configured_source(error) || !open_odometry(error) || !open_engine(error) || !restore(error) ||
        !open_fleet(error) || !open_loop_fds(error)) {
        log_line(kError, "%s", error.c_str());
        return false;
    }
    notifier_.send("READY=1");
    const char* odometry = wheel_ == nullptr                  ? "visual odometry"
                           : c_.visual_odometry && source_.playback != nullptr
                               ? "visual odometry, the recording's compass (if any) heading the templates"
                           : c_.visual_odometry               ? "visual odometry, the compass heading the templates"
                           : source_.playback != nullptr      ? "the recording's odometry"
                           : robot_odometry_.compass_stats() ? "wheel encoders fused with the compass"
                                                              : "wheel encoders";
    log_line(kInfo, "ready: %dx%d frames, %s, state in %s", frame_.width, frame_.height, odometry,
             c_.state_directory.c_str());
    return true;
}

bool Daemon::open_configured_source(std::string& error) {
    if (open_source(c_, source_, error)) return true;
    error = config_path_ + ": key '" + source_key(c_.source) + "': " + error;
    return false;
}

// The encoders and the compass (a camera source); a recording brings its own odometry.
bool Daemon::open_odometry(std::string& error) {
#ifdef RATSLAMD_HOST_SOURCES
    if (source_.playback != nullptr) {
        wheel_ = &source_.playback->odometry();
        if (c_.visual_odometry) {  // the camera moves the robot; compass.csv heads its templates
            recording_compass_ = std::make_unique<drivers::CompassOf>(*wheel_);
            wheel_ = recording_compass_.get();
        }
        return true;
    }
#endif
    if (c_.visual_odometry && !c_.compass.enabled) return true;
    std::string key;
    if (!robot_odometry_.open(c_.encoders, c_.compass, drivers::real_sys(), key, error)) {
        error = config_path_ + ": key '" + key + "': " + error;
        return false;
    }
    wheel_ = robot_odometry_.source();
    return true;
}

bool Daemon::open_engine(std::string& error) {
    const int w = source_.frames->width(), h = source_.frames->height();
    if (const ParamError pe = validate(c_.engine.params, w, h)) {
        error = config_path_ + ": key '" + pe.key + "' " + pe.message + " (images are " + std::to_string(w) + "x" +
                std::to_string(h) + ")";
        return false;
    }
    // The capacities (vt_max_templates, exp_max_*) are allocated here, once.
    FleetParams fleet;
    fleet.evidence.min_matches = c_.fleet.merge_matches;
    fleet.confirm_m = c_.fleet.confirm_m;
    fleet.confirm_compass_m = c_.fleet.confirm_compass_m;
    fleet.evidence.compass_tolerance = compass_tolerance_from_deg(c_.fleet.merge_compass_deg);
    fleet.confirm_gap_m = c_.fleet.confirm_gap_m;
    fleet.look_back_per_tick = static_cast<std::uint32_t>(c_.fleet.look_back_per_tick);
    fleet.evidence_templates_per_frame = static_cast<std::uint32_t>(c_.fleet.evidence_templates_per_frame);
    fleet.max_peers = static_cast<std::uint32_t>(c_.fleet.max_peers);
    member_ = std::make_unique<FleetMember>(c_.engine.params, c_.robot_id, w, h, fleet);
    frame_.allocate(w, h);
    loop_ = std::make_unique<FrameLoop>(*source_.frames, wheel_, frame_, engine());
    return true;
}

// [fleet]: the key, the node and the socket, and a 50 ms timer that sends
// what is due (announcements, pulls, answers) between frames.
bool Daemon::open_fleet(std::string& error) {
    if (!c_.fleet.enabled) return true;
    fleet_ = std::make_unique<FleetLink>();
    std::string key;
    if (!fleet_->open(c_.fleet, c_.engine.params, c_.robot_id, *member_, key, error)) {
        error = config_path_ + ": key '" + key + "' in [fleet]: " + error;
        return false;
    }
    fleet_timer_fd_ = open_tick_timer(0.05);
    if (fleet_timer_fd_ < 0) {
        error = std::string("timerfd: ") + std::strerror(errno);
        return false;
    }
    log_line(kInfo, "fleet: robot %u sharing on UDP port %u%s, %zu static peer(s), up to %d peers; exchange store %.1f MB",
             c_.robot_id, c_.fleet.port,
             c_.fleet.multicast ? (" and multicast group " + c_.fleet.multicast_group).c_str() : "",
             c_.fleet.peers.size(), c_.fleet.max_peers, static_cast<double>(fleet_->node()->memory_bytes()) / 1e6);
    return true;
}

// A robot with the fleet's key but another geometry can never merge with us:
// said once per robot, since it is a configuration to mend, not traffic.
void Daemon::log_other_geometry() {
    std::uint16_t robot = 0;
    if (!fleet_->take_other_geometry(robot)) return;
    const std::string keys = structure_key_names();
    log_line(kWarning,
             "fleet: robot %u has another template or pose-cell geometry (%s must be the same on every robot): its "
             "datagrams are dropped",
             robot, keys.c_str());
}

// Every merge is logged with its evidence (or the peer event it followed).
void Daemon::log_merges() {
    const std::vector<FleetMerge>& merges = member_->merges();
    for (; merges_logged_ < merges.size(); ++merges_logged_) {
        const FleetMerge& m = merges[merges_logged_];
        char how[64];
        if (m.via == c_.robot_id)
            std::snprintf(how, sizeof how, m.at_rest ? "%u consistent matches of its map, at rest" : "%u consistent matches",
                          m.evidence);
        else
            std::snprintf(how, sizeof how, "robot %u's merge event", m.via);
        log_line(kInfo,
                 "merged robot %u into this robot's frame at frame %" PRIu64 " (t %.2f s, at %.2f, %.2f) on %s: "
                 "%u joins (%u closing), %u of its places agree and %u disagree; g = (%.3f m, %.3f m, %.1f deg)",
                 m.peer, m.frame, m.t, m.x, m.y, how, m.joins, m.closing_joins, m.overlap_agreeing, m.overlap_disagreeing,
                 m.transform.tx, m.transform.ty, m.transform.rot * 57.29577951308232);
    }
}

// A closure (a run of meetings with a peer's places off where the map had
// the robot: a loop closed between the maps) is logged as it is found; the
// joins where the map agreed are routine and only counted in the status line.
void Daemon::log_meetings() {
    const MeetingCounters& now = member_->meetings();
    char line[256];
    if (meeting_closure_line(line, sizeof line, frames(), now, meetings_logged_) == 0) return;
    log_line(kInfo, "%s", line);
    meetings_logged_ = now;
}

void Daemon::on_fleet_timer() {
    std::uint64_t expirations = 0;
    if (read(fleet_timer_fd_, &expirations, sizeof expirations) < 0) return;
    // A robot whose recording is over still relaxes what its peers send.
    if (recording_over_) member_->idle();
    fleet_->on_timer(monotonic_ms());
}

bool Daemon::restore(std::string& error) {
    if (const int n = remove_interrupted_writes(c_.state_directory))
        log_line(kInfo, "removed %d temporary file(s) of interrupted snapshot writes", n);
    Loaded loaded;
    FleetState fleet;
    const LoadResult r =
        load_newest(c_.state_directory, engine().robot(), frame_.width, frame_.height, loaded, fleet, error);
    for (const std::string& bad : loaded.set_aside) log_line(kWarning, "corrupt snapshot set aside: %s", bad.c_str());
    if (r == LoadResult::kFailed) return false;
    if (r == LoadResult::kNone) {
        log_line(kInfo, "no snapshot in %s: starting a new map", c_.state_directory.c_str());
        return true;
    }
    // The peers it had merged stay merged: their deltas go straight into the
    // map, and its merge events are offered again (the exchange forgot them).
    if (!member_->restore_state(fleet, error)) {
        error = c_.state_directory + "/" + loaded.name + ": " + error;
        return false;
    }
    merges_logged_ = member_->merges().size();
    log_line(kInfo, "restored %s: %" PRIu64 " frames, %u templates, %u experiences, %zu peer(s) merged",
             loaded.name.c_str(), loaded.frames, engine().map().templates().size(),
             engine().map().experiences().size(), fleet.merged.size());
    frames_at_snapshot_ = frames_at_ping_ = frames_at_start_ = loaded.frames;
    if (source_.camera != nullptr) {
        forget_last_frame_time();
        // Since the snapshot the robot may have driven on (up to
        // snapshot_interval_s before a crash) or been carried while off: the
        // first frame is an odometry gap, so the robot goes on from its
        // snapshot's experience only if it still sees that experience's view.
        engine().robot().mark_odometry_gap();
    }
    return resume_recording(loaded.frames, error);
}

// A live camera's times are on this boot's monotonic clock, not the one the
// snapshot's last frame was timed by: the first frame after a restart gets
// no interval (as the very first frame), instead of a meaningless one.
void Daemon::forget_last_frame_time() {
    Robot::State s = engine().robot().state();
    s.has_t_prev = false;
    engine().robot().restore(s);
}

// A replayed recording continues with the frame after the ones the map has seen.
bool Daemon::resume_recording(std::uint64_t frames, std::string& error) {
    if (source_.playback == nullptr || frames == 0) return true;
#ifdef RATSLAMD_HOST_SOURCES
    if (source_.playback->skip(frames, frame_) == drivers::ReadResult::kFrame) return true;
#endif
    error = "the recording has fewer than the snapshot's " + std::to_string(frames) + " frames";
    if (!source_.frames->last_error().empty()) error += ": " + source_.frames->last_error();
    return false;
}

bool Daemon::open_loop_fds(std::string& error) {
    // Ticks twice per watchdog interval (as sd_watchdog_enabled(3) advises), at least once a second.
    if (notifier_.watchdog_usec() > 0) tick_s_ = std::min(1.0, static_cast<double>(notifier_.watchdog_usec()) * 0.5e-6);
    tick_s_ = std::min(tick_s_, c_.snapshot_interval_s);
    signal_fd_ = open_signal_fd();
    timer_fd_ = open_tick_timer(tick_s_);
    if (signal_fd_ < 0 || timer_fd_ < 0) {
        error = std::string("signalfd/timerfd: ") + std::strerror(errno);
        return false;
    }
    last_snapshot_s_ = monotonic_s();
    return true;
}

int Daemon::run() {
    for (;;) {
        const int source_fd = recording_over_ ? -1 : source_.frames->poll_fd();
        const bool always_ready = source_fd < 0 && !recording_over_;
        const int odometry_fd = wheel_ != nullptr ? wheel_->poll_fd() : -1;
        const int fleet_fd = fleet_ ? fleet_->fd() : -1;
        pollfd fds[6] = {{signal_fd_, POLLIN, 0}, {timer_fd_, POLLIN, 0},    {source_fd, POLLIN, 0},
                         {odometry_fd, POLLIN, 0}, {fleet_fd, POLLIN, 0}, {fleet_timer_fd_, POLLIN, 0}};
        // An unpaced replay (fd -1, ignored by poll) is always ready: just look at the others.
        if (poll(fds, 6, always_ready ? 0 : -1) < 0 && errno != EINTR) {
            log_line(kError, "poll: %s", std::strerror(errno));
            return 1;
        }
        if (fds[0].revents & POLLIN) {
            signalfd_siginfo info{};
            if (read(signal_fd_, &info, sizeof info) == static_cast<ssize_t>(sizeof info)) {
                log_line(kInfo, "signal %u: stopping", info.ssi_signo);
                notifier_.send("STOPPING=1");
                return snapshot("stop") ? 0 : 1;
            }
        }
        if (fds[1].revents & POLLIN) on_tick();
        // Encoder events and CAN frames are taken in as they come, so the kernel's queues never fill.
        if (fds[3].revents & (POLLIN | POLLERR)) drain_odometry();
        if (fds[4].revents & POLLIN) {
            fleet_->on_readable(monotonic_ms());
            log_merges();
            log_other_geometry();
        }
        if (fds[5].revents & POLLIN) on_fleet_timer();
        if ((always_ready || (fds[2].revents & (POLLIN | POLLERR | POLLHUP))) && !on_frame_ready()) return exit_code_;
    }
}

bool Daemon::on_frame_ready() {
    const StepResult r = loop_->step();
    if (r == StepResult::kProcessed) {
        disconnected_ = false;
        if (fleet_) {
            member_->observe(loop_->last());
            fleet_->after_frame(monotonic_ms());
            log_merges();
            log_meetings();
        }
        if (loop_->odometry_failed() && !odometry_failing_)
            log_line(kWarning, "wheel odometry: %s", wheel_->last_error().c_str());
        odometry_failing_ = loop_->odometry_failed();
        if (const drivers::CompassStats* compass = robot_odometry_.compass_stats();
            compass != nullptr && compass_watch_.failing_started(*compass))
            log_line(kWarning, "compass: no reading (not ready, saturated or a bus error): %s",
                     c_.visual_odometry ? "the templates go without a heading" : "the wheels alone turn the robot");
        report_full_arenas();
        solve_if_at_rest();
        return true;
    }
    if (r == StepResult::kNone) return true;
    if (r == StepResult::kDisconnected) {
        if (!disconnected_) log_line(kWarning, "camera disconnected: %s", source_.frames->last_error().c_str());
        disconnected_ = true;
        return true;
    }
    if (r == StepResult::kEnd && fleet_) {
        log_line(kInfo, "end of the recording after %" PRIu64 " frames; sharing with peers until stopped", frames());
        recording_over_ = true;
        return snapshot("end");
    }
    if (r == StepResult::kEnd) {
        log_line(kInfo, "end of the recording after %" PRIu64 " frames", frames());
        // At rest for good: solved as `ratslam replay` solves at the end (a
        // fleet robot's idle() solves once what its peers send has settled),
        // unless solved standing, or restored from the end of the recording.
        const double t0 = monotonic_s();
        const PoseGraphResult solve = frames() > frames_at_start_
                                          ? solve_at_rest(engine().map().experiences(), c_.engine.params.em)
                                          : PoseGraphResult{};
        if (solve.solved) log_solve("at the end of the recording", solve, (monotonic_s() - t0) * 1e3);
        exit_code_ = snapshot("end") ? 0 : 1;
    } else {
        // Save what was mapped, then fail: Restart=on-failure starts over from the snapshot.
        log_line(kError, "frame source: %s", source_.frames->last_error().c_str());
        snapshot("error");
        exit_code_ = 1;
    }
    send_status();
    notifier_.send("STOPPING=1");
    return false;
}

// An arena that fills is reported once (a warning); the run goes on with the
// rules of docs/configuration.md ("When an arena is full") and the refusals
// are counted in the status line and the map's counters.
void Daemon::report_full_arenas() {
    const RobotCounters& n = engine().robot().counters();
    const Params& p = c_.engine.params;
    if (n.templates_refused > 0 && !templates_full_) {
        templates_full_ = true;
        log_line(kWarning, "template arena full (vt_max_templates = %u): new views take their best match",
                 p.lv.vt_max_templates);
    }
    if (n.experiences_refused > 0 && !experiences_full_) {
        experiences_full_ = true;
        log_line(kWarning, "experience arena full (exp_max_experiences = %u): no new experiences",
                 p.em.exp_max_experiences);
    }
    if (n.links_refused > 0 && !links_full_) {
        links_full_ = true;
        log_line(kWarning, "link arena full (exp_max_links = %u): no new links", p.em.exp_max_links);
    }
}

// Standing still, the robot's map is solved between frames (after a second
// of standing, then only if it changed, each wait twice the last:
// Robot::solve_if_at_rest). The frame that follows waits for it: the robot
// is not moving.
void Daemon::solve_if_at_rest() {
    const double t0 = monotonic_s();
    const PoseGraphResult r = member_->solve_if_at_rest();
    if (!r.solved) return;
    char when[64];
    std::snprintf(when, sizeof when, "at rest (standing still %.1f s)", engine().robot().still_s());
    log_solve(when, r, (monotonic_s() - t0) * 1e3);
}

void Daemon::log_solve(const char* when, const PoseGraphResult& r, double ms) {
    const ExperienceMap& em = engine().map().experiences();
    log_line(kInfo, "map solved %s: %u experiences, %u links, %d Gauss-Newton steps, cost %.1f -> %.1f, %.1f ms",
             when, em.size(), em.link_count(), r.iterations, r.cost_before, r.cost_after, ms);
}

// A failing encoder source is reported once per run of failures; the frames go
// on with the counts it has.
void Daemon::drain_odometry() {
    const bool failed = !wheel_->drain();
    if (failed && !odometry_failing_) log_line(kWarning, "wheel odometry: %s", wheel_->last_error().c_str());
    odometry_failing_ = failed;
}

void Daemon::on_tick() {
    std::uint64_t expirations = 0;
    if (read(timer_fd_, &expirations, sizeof expirations) < 0) return;
    send_status();
    // Pings while frames go through; once a fleet robot's recording is over,
    // while its loop runs (it relaxes and shares on the fleet timer).
    if (notifier_.watchdog_usec() > 0 && (recording_over_ || watchdog_due(frames(), frames_at_ping_))) {
        notifier_.send("WATCHDOG=1");
        frames_at_ping_ = frames();
    }
    if (monotonic_s() - last_snapshot_s_ >= c_.snapshot_interval_s && frames() != frames_at_snapshot_)
        snapshot("periodic");
}

void Daemon::send_status() {
    char status[512];  // the longest fields' widths fit
    const RobotCounters& n = engine().robot().counters();
    int len = std::snprintf(status, sizeof status,
                            "STATUS=frames %" PRIu64 ", templates %u, experiences %u, dropped %" PRIu64
                            ", refused %u/%u/%u",
                            frames(), engine().map().templates().size(), engine().map().experiences().size(),
                            dropped(), n.templates_refused, n.experiences_refused, n.links_refused);
    if (const drivers::CompassStats* compass = robot_odometry_.compass_stats();
        compass != nullptr && len > 0 && static_cast<std::size_t>(len) < sizeof status)
        len += compass_status(status + len, sizeof status - static_cast<std::size_t>(len), *compass);
    if (fleet_ && len > 0 && static_cast<std::size_t>(len) < sizeof status)
        std::snprintf(status + len, sizeof status - static_cast<std::size_t>(len),
                      ", peers %zu, merged %zu, met again %u joins / %u closures, packets dropped %" PRIu64
                      ", structure %016" PRIx64 ", map %s",
                      fleet_->peers(), member_->merges().size(), member_->meetings().joins,
                      member_->meetings().closures, fleet_->dropped(), structure_digest(member_->map()),
                      member_->settled() ? "settled" : "relaxing");
    notifier_.send(status);
}

bool Daemon::snapshot(const char* why) {
    std::string name, error;
    last_snapshot_s_ = monotonic_s();
    if (!write_snapshot(c_.state_directory, member_->robot(), member_->saved_state(), frame_.width, frame_.height,
                        c_.snapshots_kept, name, error)) {
        log_line(kError, "snapshot (%s): %s", why, error.c_str());
        return false;
    }
    frames_at_snapshot_ = frames();
    log_line(kInfo, "snapshot (%s) %s: frames %" PRIu64 ", templates %u, experiences %u", why, name.c_str(), frames(),
             engine().map().templates().size(), engine().map().experiences().size());
    return true;
}

void usage(std::FILE* f) { std::fputs("usage: ratslamd --config FILE.toml\n", f); }

}  // namespace
}  // namespace ratslam::daemon

int main(int argc, char** argv) {
    using namespace ratslam::daemon;
    if (argc == 2 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0)) {
        usage(stdout);
        return 0;
    }
    if (argc != 3 || std::strcmp(argv[1], "--config") != 0) {
        usage(stderr);
        return 2;
    }
    DaemonConfig config;
    std::string error;
    if (!load_daemon_config(argv[2], config, error)) {
        log_line(kError, "%s", error.c_str());
        return 1;
    }
    Daemon daemon(config, argv[2]);
    if (!daemon.start()) return 1;
    return daemon.run();
}
