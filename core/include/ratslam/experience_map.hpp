// The experience map G = [E, L]: a graph of experiences (map poses tied to a
// pose-cell position and a view template) and links carrying the odometry
// between them. Arenas sized at start-up; adjacency kept as intrusive lists.
#pragma once

#include <cstdint>
#include <vector>

#include "ratslam/angles.hpp"
#include "ratslam/id_index.hpp"
#include "ratslam/ids.hpp"
#include "ratslam/params.hpp"
#include "ratslam/pose_cells.hpp"

namespace ratslam {

struct Experience {
    GlobalId id;
    double x = 0.0, y = 0.0, th = 0.0;  // map pose (m, m, rad)
    CellPose pc;                        // pose-cell position it stands for
    std::uint32_t template_index = kNone;
    double t_created = 0.0;
    std::uint32_t next_same_template = kNone;  // list of a template's experiences
    std::uint32_t first_out = kNone, first_in = kNone;
};

struct Link {
    GlobalId id;
    std::uint32_t from = kNone, to = kNone;
    double d = 0.0;        // distance from `from` to `to`
    double heading = 0.0;  // direction of `to` seen from `from`, relative to from.th
    double facing = 0.0;   // to.th - from.th
    double dt = 0.0;       // travel time between them
    std::uint32_t next_out = kNone, next_in = kNone;
};

// Relative motion from one pose to another expressed as a link's geometry.
struct LinkGeometry {
    double d = 0.0, heading = 0.0, facing = 0.0;
};

class ExperienceMap {
public:
    explicit ExperienceMap(const ExperienceMapParams& params);

    std::uint32_t size() const { return static_cast<std::uint32_t>(count_); }
    std::uint32_t link_count() const { return static_cast<std::uint32_t>(link_count_); }
    std::uint32_t capacity() const { return static_cast<std::uint32_t>(experiences_.size()); }
    std::uint32_t link_capacity() const { return static_cast<std::uint32_t>(links_.size()); }
    const Experience& experience(std::uint32_t i) const { return experiences_[i]; }
    Experience& experience(std::uint32_t i) { return experiences_[i]; }
    const Link& link(std::uint32_t i) const { return links_[i]; }
    Link& link(std::uint32_t i) { return links_[i]; }

    // Appends an experience; kNone when the arena is full. The caller keeps
    // the template's list of experiences (see SharedMap).
    std::uint32_t add_experience(const Experience& e);
    // Appends a link from -> to; kNone when the arena is full.
    std::uint32_t add_link(GlobalId id, std::uint32_t from, std::uint32_t to, LinkGeometry g, double dt);
    // True when a link from -> to (either direction) exists already.
    bool linked(std::uint32_t a, std::uint32_t b) const;
    // An experience's or link's index by its GlobalId, or kNone (constant
    // time: IdIndex). Ids are fixed once added, but for rename_link.
    std::uint32_t find_experience(GlobalId id) const;
    std::uint32_t find_link(GlobalId id) const;
    // Gives link i a new id (a fleet robot renumbers its joins as its own).
    void rename_link(std::uint32_t i, GlobalId id);

    // Graph relaxation: `loops` passes; in each, every link moves both of its
    // ends towards agreement by exp_correction of the disagreement (position
    // and heading; exp_peer_correction when the ends are two robots'
    // experiences), in place, in link order. Returns the link updates made
    // (loops x links).
    std::uint64_t relax(int loops);
    // The same with link i's correction divided by parallel[i] (the offline
    // merge's rule, beyond OpenRatSLAM: see parallel_link_counts in
    // merge.hpp for why). A link without an entry, or with 0, counts 1.
    std::uint64_t relax_shared(int loops, const std::vector<std::uint32_t>& parallel);
    // relax_shared for `min_loops` passes, then on until the map has settled
    // (settled(): two passes in a row whose residuals agree to 1e-6), at most
    // `max_loops` passes in all: a merged map's closures reach round a long
    // loop only after many passes (roads seed 1: 0.275 m after 1,000 passes,
    // 0.110 m settled after 5,720). Off the per-frame path. Returns the
    // passes made.
    int relax_shared_until_settled(int min_loops, int max_loops, const std::vector<std::uint32_t>& parallel);
    // One frame's relaxation, bounded by exp_relax_max_updates: relax(loops)
    // when loops x links is within it; otherwise exactly that many link
    // updates, continuing the cyclic link-order sweep where the previous
    // bounded call stopped. Nothing on a solved() map. Returns the link
    // updates made.
    std::uint64_t relax_bounded(int loops);
    // Where the next budgeted sweep starts (a link index), for map files: a
    // resumed run continues the sweep exactly. Values past the links wrap to 0.
    std::size_t relax_cursor() const { return relax_cursor_; }
    void set_relax_cursor(std::size_t link) { relax_cursor_ = link < link_count_ ? link : 0; }

    // Relaxation at rest (no frame): exactly `updates` link updates of the
    // cyclic sweep (from relax_cursor), each whole pass measured for
    // settled(). Returns the link updates made.
    std::uint64_t relax_at_rest(std::uint64_t updates);
    // True once relaxation at rest has stopped changing the map: the last
    // passes' residuals (the sum of squared corrections of a whole pass, m²
    // and rad²) agreed to 1e-6 of each other, and nothing was added and no
    // frame relaxed it since. A robot at rest can stop relaxing then
    // (FleetMember::idle). A map whose links disagree grossly (a false
    // closure) may never settle: its sweep wanders instead of converging.
    bool settled() const { return stable_passes_ >= kSettledPasses; }
    // True once solve_pose_graph has moved every experience to its
    // least-squares pose and nothing was added, and nothing relaxed, since.
    // Relaxation would only move a solved map off its optimum, so a frame's
    // relax_bounded leaves it as it is.
    bool solved() const { return solved_; }
    void mark_solved() { solved_ = true; }

    // Shortest path by link time (Dijkstra), links usable both ways. Writes
    // the experience indices from `from` to `to` into `path` (cleared first;
    // reserve it to avoid allocation) and returns the total time, or a
    // negative value when `to` is unreachable.
    double shortest_path(std::uint32_t from, std::uint32_t to, std::vector<std::uint32_t>& path);

    void clear();

    static LinkGeometry geometry(double from_x, double from_y, double from_th, double to_x, double to_y,
                                 double to_th);

private:
    // Returns its squared correction when measuring; `share` divides the
    // correction (1: the link's own rate).
    template <bool kMeasure>
    double relax_link(std::size_t i, std::uint32_t share = 1);
    void end_pass(double residual);
    void unsettle();

    ExperienceMapParams p_;
    std::vector<Experience> experiences_;
    std::vector<Link> links_;
    std::size_t count_ = 0, link_count_ = 0;
    std::size_t relax_cursor_ = 0;  // next link of a budgeted sweep
    static constexpr int kSettledPasses = 2;  // stable passes in a row that make it settled
    double pass_residual_ = 0.0;       // of the measured sweep's pass so far
    double last_pass_residual_ = -1.0; // of the last whole pass (< 0: none yet)
    int stable_passes_ = 0;            // passes in a row whose residual did not change
    bool solved_ = false;              // see solved()
    // Dijkstra work arrays, sized with the arena.
    std::vector<double> dist_;
    std::vector<std::uint32_t> prev_, heap_, heap_pos_;
    IdIndex experience_index_, link_index_;
};

}  // namespace ratslam
