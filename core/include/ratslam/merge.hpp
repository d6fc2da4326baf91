// Brain-to-brain mapping: merging robot B's shared structure X^b = [V, B, G]
// into robot A's, thesis section 3.3.2.3 (equations 3.4-3.23).
//
// When B's view V_q^b matches A's template V_k^a, two transforms relate the
// robots' frames:
//   f  (eq. 3.8-3.10, 3.13): a whole-cell shift of pose-cell coordinates,
//      c' = c + (dx, dy, dth), wrapped; B's pose cells and template links move
//      by it;
//   g  (eq. 3.18-3.19): a rigid map transform p' = H (p - p_q) + p_r that takes
//      B's experience e_q onto A's experience e_r; h (eq. 3.20) is its rotation.
// Merging is off the per-frame path: it allocates, but never throws. Relaxing
// the merged map (ExperienceMap::relax) is the caller's business.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ratslam/engine.hpp"
#include "ratslam/experience_map.hpp"
#include "ratslam/ids.hpp"
#include "ratslam/pose_cells.hpp"

namespace ratslam {

// Robot number reserved for the links a merge creates to join two maps
// (eq. 3.23); their GlobalId.seq is one more than the largest such seq in
// either map, so joins stay distinct within the merged map.
inline constexpr std::uint16_t kMergeRobot = 0xFFFF;

struct MergeTransform {
    // f: pose-cell shift in whole cells, each in [0, dim).
    int dx = 0, dy = 0, dth = 0;
    // g: p' = R(rot) p + (tx, ty), th' = th + rot. Written as eq. 3.19,
    // p' = H (p - p_q) + p_r with H the rotation by rot and
    // (tx, ty) = p_r - H p_q.
    //
    // Sign: the thesis writes H with theta_q - theta_r; we use
    // rot = theta_r - theta_q, the angle that takes B's frame onto A's, so
    // that g(p_q) = p_r including the heading (th_q + rot = th_r). With the
    // thesis' sign g would rotate the wrong way whenever the robots' map
    // frames differ in heading.
    double rot = 0.0, tx = 0.0, ty = 0.0;
    // The pose-cell dimensions f wraps into (compute_transform sets them).
    int dim_xy = 0, dim_th = 0;
    // Beyond the thesis: f also turns B's (x, y) cells about this pivot (B's
    // link of the matched view) by the heading shift dth. Path integration
    // moves a packet along its heading cell, so once B's headings are
    // shifted by dth, B's later motion in the (x, y) cells is turned by
    // dth * 360 / dim_th degrees; B's template links and experiences must
    // turn with it or only those near the match would stay consistent. With
    // dth = 0 this is the thesis' pure shift (eq. 3.8-3.10).
    float pivot_x = 0.0f, pivot_y = 0.0f;
    // Fractions of a cell added to (dx, dy, dth) when f moves template links
    // and experiences (apply_f), never when a robot's activity is rolled
    // (whole cells). compute_transform leaves them 0, the thesis' whole-cell
    // f. A fleet robot, which never rolls its activity, sets them so that f
    // turns by exactly g's rotation (fit_f_to_g): a whole-cell turn is up to
    // 5 degrees off g's (36 heading cells), which puts a peer's experiences
    // further from their pose cells the further they are from the match.
    float fine_x = 0.0f, fine_y = 0.0f, fine_th = 0.0f;
};

// g applied to a map pose (heading wrapped to (-pi, pi]).
MapPose apply_g(const MergeTransform& t, const MapPose& p);
// h: the rotation of g alone, applied to a vector.
void apply_h(const MergeTransform& t, double& x, double& y);
// f applied to a pose-cell position, wrapped into [0, dim_xy)^2 x [0, dim_th):
// the (x, y) offset from the pivot turned by dth cells of heading, then the
// pivot shifted by (dx, dy); th shifted by dth.
CellPose apply_f(const MergeTransform& t, CellPose c);

// The transform taking A's frames back onto B's: apply_f(inverse(t),
// apply_f(t, c)) == c and likewise for g (up to rounding).
MergeTransform inverse(const MergeTransform& t);
// `second` after `first` (first: C -> B, second: B -> A; the result C -> A),
// for a robot that places a third robot through one it merged already. g is
// exact; so is f, whose shifts keep their fractions of a cell in fine_*.
// Both must have the same dimensions.
MergeTransform compose(const MergeTransform& second, const MergeTransform& first);
// f's heading shift made exactly g's rotation less `frame_turn` (its fraction
// in fine_th), the (x, y) shift kept unrounded (pc_a - pc_b at the match, given
// in cells). g turns B's map onto A's, f B's pose cells onto A's: the two
// differ by how much further A's map is turned from its pose cells than B's
// (frame_turn = map_turn_from_cells(A's experience) - that of B's, at the
// match). Robots that start their maps facing different exp_initial_em_deg
// differ by that much.
void fit_f_to_g(MergeTransform& t, double shift_x, double shift_y, double frame_turn);
// How far an experience's map heading is turned from its pose-cell heading
// (radians, wrapped): exp_initial_em_deg for a map that has not been relaxed.
double map_turn_from_cells(const Experience& e, int dim_th);
// The identity for pose cells of these dimensions.
MergeTransform identity_transform(int dim_xy, int dim_th);

// g from the two matched experiences: g(e_q) = e_r (sets rot, tx, ty only).
void map_transform(const Experience& e_q, const Experience& e_r, MergeTransform& t);
// The same from two map poses: g(q) = r.
void map_transform(const MapPose& q, const MapPose& r, MergeTransform& t);

// The transform relating B to A from the matched views V_k^a (a_template) and
// V_q^b (b_template), e_q = b_experience (B's experience of the matched view,
// normally B's current one) and e_r = the first experience of A's template.
//   f = round(link_a - link_b), th also corrected by the relative heading of
//   the match in cells (panoramic views; heading of B's view minus A's
//   template's, as LocalView::match reports it), each wrapped into [0, dim).
//   g: as map_transform. When an index is out of range or A's template has
//   no experience, g is the identity (f is still computed when both template
//   indices are valid, else zero).
// The relative heading only corrects f: g keeps g(p_q) = p_r exactly,
// heading included, as the thesis' zero-length join (eq. 3.23) assumes.
MergeTransform compute_transform(const SharedMap& a, std::uint32_t a_template, const SharedMap& b,
                                 std::uint32_t b_template, std::uint32_t b_experience, int dim_xy, int dim_th,
                                 float relative_heading);

struct MergeResult {
    // Index remaps from B's map into the merged one: template_map[j] is
    // where B's template j now lives, experience_map[j] B's experience j,
    // link_map[j] B's link j (kNone for a link that was not added because
    // it was there already).
    std::vector<std::uint32_t> template_map, experience_map, link_map;
    std::uint32_t templates_added = 0, experiences_added = 0, links_added = 0;
    // The link joining e_q' to e_r (eq. 3.23), or kNone when they were
    // linked (or the same experience) already.
    std::uint32_t join_link = kNone;
};

// Merges B's shared structure into A's (eq. 3.11-3.23), A being the base:
//   * V, B: B's templates are appended, except the matched one (it maps onto
//     A's template a_template, eq. 3.11) and any whose GlobalId A already has
//     (mapped onto that one, so no template is ever duplicated); their links
//     are shifted by f (eq. 3.13).
//   * G: B's experiences are appended with poses transformed by g and
//     pose-cell positions by f (eq. 3.21), their templates remapped and
//     threaded onto the templates' experience lists; an experience whose
//     GlobalId A already has is mapped onto that one instead.
//     B's links are appended with their endpoints remapped (eq. 3.22); a link
//     whose GlobalId A already has is skipped. A link's geometry is relative
//     to its `from` experience (distance, direction seen from `from` relative
//     to from.th, to.th - from.th), which a rigid transform leaves unchanged,
//     so h is the identity on it; dt is kept.
//   * e_q' (b_experience merged) is joined to e_r (a_experience) by a link of
//     zero length and zero time (eq. 3.23).
// GlobalIds are kept, so nothing is renumbered. Refuses (false, `error` says
// which arena or argument) if an index is invalid, the template sizes differ
// or an arena would overflow; `a` is then unchanged.
bool merge_into(SharedMap& a, const SharedMap& b, std::uint32_t a_template, std::uint32_t b_template,
                std::uint32_t b_experience, std::uint32_t a_experience, const MergeTransform& t, MergeResult& out,
                std::string& error);

// Places and parallel links (beyond the thesis; the offline merge's
// relaxation, ExperienceMap::relax_shared). A join (a link of zero time
// between two robots' experiences: eq. 3.23's, of zero length, or one
// spanning the views' offset along the track, exp_join_along_track) makes
// its two ends one place; each experience is a place of its own until
// joined. A robot's own links always take time, so one is never taken for a
// join.
bool is_join(const ExperienceMap& map, const Link& l);
// For each link of `map`, how many links (it included, joins aside) run
// between the same two places, either way round; 1 for a join. A single
// robot links two experiences once; an offline merge joins every place both
// robots saw, so the whole overlap is two chains of links, each step
// measured by both robots' odometry. Relaxed each at its own rate, the
// overlap is twice as stiff as the rest of a loop: the loop's closure bends
// the rest to spare it, and one robot's drift pulls the other's part off
// its shape (circle: 0.074 m, +31% on the single robot's map, against 0.056
// m shared). Without joins every count is 1. The on-line maps (a robot, a
// fleet member) relax each link at its own rate: there a robot re-localises
// on its peer's experiences instead of doubling them, and sharing measured
// no better (docs/fleet.md). Allocates; off the per-frame path.
std::vector<std::uint32_t> parallel_link_counts(const ExperienceMap& map);

// Moves robot B's own state onto the merged map in place (eq. 3.10): its pose
// cells are rolled by f, its best estimate shifted by f, its current
// experience and previous template remapped, and its per-template view-cell
// activity moved to the templates' new indices. The relative pose (motion
// since the current experience, in that experience's frame) is unchanged by
// a rigid transform. Precondition: the robot's map already holds the merged
// map (for example `robot.map() = merged;`) while its own state still
// refers to B's old indices. False (robot unchanged) when a remapped index
// does not fit the robot's arrays.
bool shift_robot(Robot& robot, const MergeTransform& t, const MergeResult& remap, std::string& error);

// The same for a robot built on the merged map: `to` takes `from`'s whole
// private state (pose cells, dead reckoning, view-cell activity, visual
// odometry, counters and sequence numbers), moved by f and the remap. `to`
// must have `from`'s id and pose-cell dimensions.
bool move_robot(const Robot& from, Robot& to, const MergeTransform& t, const MergeResult& remap,
                std::string& error);

}  // namespace ratslam
