// The RatSLAM engine: a robot's own state (pose cells, dead reckoning, view
// cell activity) working on a shared structure X = [V, B, G] (templates, their
// pose-cell links, the experience map), as in thesis section 3.3.2.2.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "ratslam/experience_map.hpp"
#include "ratslam/image.hpp"
#include "ratslam/local_view.hpp"
#include "ratslam/params.hpp"
#include "ratslam/pose_cells.hpp"
#include "ratslam/pose_graph.hpp"
#include "ratslam/visual_odometry.hpp"

namespace ratslam {

// The part of a robot's state that several robots can share: templates V,
// their links to the pose cells B (inside TemplateStore::Info) and the
// experience map G.
class SharedMap {
public:
    explicit SharedMap(const Params& params);

    TemplateStore& templates() { return templates_; }
    const TemplateStore& templates() const { return templates_; }
    ExperienceMap& experiences() { return experiences_; }
    const ExperienceMap& experiences() const { return experiences_; }

    // Adds an experience and threads it onto its template's list.
    std::uint32_t add_experience(const Experience& e);
    void clear();

private:
    TemplateStore templates_;
    ExperienceMap experiences_;
};

enum class Stage { VisualOdometry, LocalView, PoseCells, ExperienceMap, kCount };

// Called after each stage of a frame, so a caller can time the stages without
// the engine reading a clock.
class StageObserver {
public:
    virtual ~StageObserver() = default;
    virtual void stage_done(Stage stage) = 0;
};

enum class Action { None, CreateExperience, LinkExperience, SetExperience };

struct FrameResult {
    ViewMatch view;             // best match (index = the frame's template)
    bool new_template = false;  // the frame created a template
    Odometry odometry;          // what drove the frame (wheel or visual)
    double dt = 0.0;
    CellPose pose_cell;         // best pose-cell estimate after the update
    Action action = Action::None;
    std::uint32_t experience = kNone;  // current experience after the frame
    bool loop_closure = false;         // a new link between two existing experiences
    bool closure_gated = false;        // a closure refused by the loop-closure gate
    bool switch_doubted = false;       // a doubtful waiting switch dropped (exp_doubtful_match, _peer_m)
    bool lost_track = false;           // an odometry gap left the current experience
    double travel_kept = 0.0;          // m past a view's first sight kept on a step (exp_step_keeps_travel)
    std::uint32_t closure_from = kNone;
    std::uint32_t closure_to = kNone;
    std::uint64_t link_updates = 0;    // relaxation's link updates (at most exp_relax_max_updates)
};

struct RobotCounters {
    std::uint64_t frames = 0;
    std::uint32_t templates_created = 0, experiences_created = 0, links_created = 0;
    std::uint32_t loop_closures = 0;
    std::uint32_t templates_refused = 0, experiences_refused = 0, links_refused = 0;
    std::uint32_t closures_gated = 0;  // closures refused by the loop-closure gate
    std::uint32_t switches_doubted = 0;  // doubtful waiting switches dropped (exp_doubtful_match, _peer_m)
};

// The robot's pose in the experience map: the current experience and the
// motion dead-reckoned since it, in that experience's own frame.
struct RelativePose {
    std::uint32_t experience = kNone;
    double dx = 0.0, dy = 0.0, dth = 0.0;
};

// A switch onto a known experience that waits for the robot to reach the
// place its view matches best (exp_settle_frames): the robot keeps dead
// reckoning from its current experience meanwhile.
struct PendingSwitch {
    std::uint32_t target = kNone;  // the experience to switch to
    std::uint32_t templ = kNone;   // the template that matched it
    float error = 0.0f;            // that template's lowest view error so far
    RelativePose at_best;          // the robot's pose at that best match
    double time_at_best = 0.0;     // time since the current experience then
    std::uint32_t frames = 0;      // frames waited
    std::uint32_t frames_since_best = 0;  // of those, the last ones in a row that matched no better
};

// Map-frame pose of a relative pose: experience pose composed with the offset.
struct MapPose {
    double x = 0.0, y = 0.0, th = 0.0;
};
MapPose compose(const Experience& e, const RelativePose& r);
// An experience's own map pose.
inline MapPose pose_of(const Experience& e) { return MapPose{e.x, e.y, e.th}; }

// A robot whose odometry (wheels or visual) moves it slower than this stands
// still, though its camera keeps sending frames; after kAtRestAfterS of it
// (frame time) it is at rest: it looks back at its unmerged peers' maps
// (FleetMember) and has its map solved (Robot::solve_if_at_rest).
inline constexpr double kStillSpeed = 0.01;     // m/s
inline constexpr double kStillTurnRate = 0.01;  // rad/s
inline constexpr double kAtRestAfterS = 1.0;
inline bool standing_still(const Odometry& o) {
    return std::fabs(o.vtrans) < kStillSpeed && std::fabs(o.vrot) < kStillTurnRate;
}

class Robot {
public:
    Robot(const Params& params, std::uint16_t robot_id, SharedMap& map, int image_width, int image_height);

    // One camera frame at time t (s). `wheel` is the odometry since the
    // previous frame (speeds, and the compass heading if there is one);
    // nullptr, or one marked `visual`, uses visual odometry from the frame
    // (with the compass of `wheel`, if any).
    // Does not allocate.
    FrameResult process(const ImageView& image, double t, const Odometry* wheel, StageObserver* observer = nullptr);

    std::uint16_t id() const { return id_; }
    const Params& params() const { return p_; }
    SharedMap& map() { return map_; }
    const SharedMap& map() const { return map_; }
    PoseCells& pose_cells() { return pose_cells_; }
    const PoseCells& pose_cells() const { return pose_cells_; }
    LocalView& local_view() { return local_view_; }
    const LocalView& local_view() const { return local_view_; }
    const RobotCounters& counters() const { return counters_; }
    RelativePose relative_pose() const { return pose_; }
    // Where the robot is in the map: its current experience composed with
    // the motion since (before its first experience, or after losing track,
    // the map's origin facing exp_initial_em_deg composed with it).
    MapPose map_pose() const;
    // The motion between the previous frame and the next is not known: the
    // robot was carried, or one recording ends and another begins (a
    // `sequence` joint). Call before that frame's process(), which then moves
    // nothing and, unless the frame's view is still the current experience's
    // own, loses track (FrameResult::lost_track): the robot keeps its pose
    // cells and its map pose but leaves its experience, so nothing links where
    // it was to where it goes. It relocalises on a known view the pose cells
    // agree with, or starts an island of new experiences where dead reckoning
    // left it, joined to the map by its first loop closure (which the
    // loop-closure gate then allows, however far).
    void mark_odometry_gap() { gap_next_ = true; }
    // A link from experience `from` to `to` with geometry `g`, numbered as
    // this robot's own (so it travels to its peers): a join between merged
    // maps found after the merge (MapMeetings). False if the link arena is
    // full (counted in links_refused).
    bool add_join(std::uint32_t from, std::uint32_t to, const LinkGeometry& g);
    CellPose best_cell() const { return best_; }
    std::uint32_t previous_template() const { return prev_template_; }

    // How long the robot has stood still (standing_still), in frame time,
    // up to its last frame; 0 once it moves.
    double still_s() const { return still_s_; }
    bool at_rest() const { return still_s_ >= kAtRestAfterS; }
    // A robot at rest has its map solved by least squares (exp_solve_at_rest;
    // pose_graph.hpp), as a recording's end does: its map is at its best
    // while it stands, and a peer's that merged with it gets the solved
    // places. Due once it has stood still kAtRestAfterS, and again if the
    // map changed since (a peer's deltas), but each time only after twice
    // the standing of the time before (1, 2, 4, 8 s ... after the last
    // solve): a long stand beside a busy peer spends a shrinking share of
    // its time solving (docs/benchmarks.md: 0.22 s for 40,000 experiences on
    // the host). Until something changes the map, its frames leave it as
    // solved (ExperienceMap::solved). Call between frames: the solve
    // allocates and its time grows with the map, so it is never part of
    // process(). Returns what the solve did (not solved: not due).
    bool solve_due() const;
    PoseGraphResult solve_if_at_rest();

    // Everything below is the robot's private state, exposed for map files.
    struct State {
        RelativePose pose;
        CellPose best;
        std::uint32_t prev_template = kNone;
        double time_since_experience = 0.0;
        double travel_since_known = 0.0;
        double t_prev = 0.0;
        bool has_t_prev = false;
        std::uint64_t frame = 0;
        RobotCounters counters;
        // Sequence numbers of what this robot created (its own GlobalId.seq).
        std::uint32_t next_template_seq = 0, next_experience_seq = 0, next_link_seq = 0;
        PendingSwitch pending;
    };
    State state() const;
    void restore(const State& s);
    // Per-template view-cell activity (decay and the frame it was last set).
    std::vector<float>& template_decay() { return decay_; }
    std::vector<std::uint64_t>& template_decay_frame() { return decay_frame_; }
    const std::vector<float>& template_decay() const { return decay_; }
    const std::vector<std::uint64_t>& template_decay_frame() const { return decay_frame_; }
    VisualOdometry& visual_odometry() { return vo_; }
    const VisualOdometry& visual_odometry() const { return vo_; }
    CompassHeading& compass_heading() { return compass_heading_; }
    const CompassHeading& compass_heading() const { return compass_heading_; }

private:
    std::uint32_t select_template(const ViewMatch& match, bool& created);
    void inject_view(std::uint32_t index, float relative_heading);
    void dead_reckon(const Odometry& odo, double dt);
    Action choose_action(std::uint32_t templ, float error, double t, FrameResult& result);
    // What a frame does to a waiting switch: it waits on, is made at its best
    // match, or is dropped (a doubtful match the frame does not bear out).
    enum class WaitOutcome { Wait, Settle, Drop };
    WaitOutcome pending_outcome(const FrameResult& result);
    bool pending_doubtful() const;
    bool short_of_peer_place() const;
    bool target_leads_to(std::uint32_t templ) const;
    void drop_doubtful(FrameResult& result);
    bool still_here(std::uint32_t templ) const;
    std::uint32_t nearest_experience(std::uint32_t templ, float& delta) const;
    Action relocalise(std::uint32_t templ, double t);
    Experience map_origin() const;
    void lose_track();
    Action settle_switch(FrameResult& result);
    double travel_past_first_sight(const RelativePose& at, std::uint32_t target) const;
    std::uint32_t where_learned(std::uint32_t templ) const;
    Action switch_to(std::uint32_t target, std::uint32_t templ, float error, FrameResult& result);
    std::uint32_t create_experience(std::uint32_t templ, double t);
    void link_to(std::uint32_t target, FrameResult& result);
    bool closure_passes_gate(std::uint32_t target) const;
    bool link_from_current(std::uint32_t target);
    // Adds a link numbered as this robot's next, counting it (or its refusal).
    bool add_own_link(std::uint32_t from, std::uint32_t to, const LinkGeometry& g, double dt);
    bool is_own_newest(std::uint32_t templ) const;

    Params p_;
    std::uint16_t id_;
    SharedMap& map_;
    LocalView local_view_;
    PoseCells pose_cells_;
    VisualOdometry vo_;
    CompassHeading compass_heading_;  // visual odometry's turns headed by the compass
    std::vector<float> decay_;
    std::vector<std::uint64_t> decay_frame_;
    RelativePose pose_;
    CellPose best_;
    std::uint32_t prev_template_ = kNone;
    double time_since_experience_ = 0.0;
    // Distance travelled since the robot was last on known ground, for the
    // loop-closure gate (exp_closure_gate_m).
    double travel_since_known_ = 0.0;
    double t_prev_ = 0.0;
    bool has_t_prev_ = false;
    std::uint64_t frame_ = 0;
    RobotCounters counters_;
    std::uint32_t next_template_seq_ = 0, next_experience_seq_ = 0, next_link_seq_ = 0;
    PendingSwitch pending_;
    bool gap_next_ = false;  // set by mark_odometry_gap(), for the next frame only
    double still_s_ = 0.0;           // standing still for this long (frame time)
    // The stand's next solve is due at still_s_ = next_solve_s_; the one
    // after, solve_gap_s_ after that one.
    double next_solve_s_ = kAtRestAfterS, solve_gap_s_ = kAtRestAfterS;
    double compass_ = kNoCompass;  // this frame's Odometry::compass, for the templates it learns
};

// A single robot with a map of its own.
class Engine {
public:
    Engine(const Params& params, std::uint16_t robot_id, int image_width, int image_height)
        : map_(params), robot_(params, robot_id, map_, image_width, image_height) {}
    Engine(const Engine&) = delete;
    Engine& operator=(const Engine&) = delete;

    FrameResult process(const ImageView& image, double t, const Odometry* wheel, StageObserver* observer = nullptr) {
        return robot_.process(image, t, wheel, observer);
    }
    SharedMap& map() { return map_; }
    const SharedMap& map() const { return map_; }
    Robot& robot() { return robot_; }
    const Robot& robot() const { return robot_; }

private:
    SharedMap map_;
    Robot robot_;
};

}  // namespace ratslam
