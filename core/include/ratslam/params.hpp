// RatSLAM parameters.
//
// Every field that exists in OpenRatSLAM keeps its name, meaning and default
// (Ball et al. 2013; see docs/configuration.md). Fields that OpenRatSLAM does
// not have are grouped at the end of each struct and documented as ours.
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace ratslam {

// Local view cells: template extraction and matching ([ratslam] section).
struct LocalViewParams {
    // Crop window in input pixels, half-open [min, max); -1 as max = full size.
    int image_crop_x_min = 0;
    int image_crop_x_max = -1;
    int image_crop_y_min = 0;
    int image_crop_y_max = -1;
    // Template size in cells (block-average downsampling of the crop).
    int template_x_size = 1;
    int template_y_size = 1;
    // Matching: shifts 0, step, ..., 2*shift (forward) or circular (panoramic).
    int vt_shift_match = 25;
    int vt_step_match = 5;
    double vt_match_threshold = 0.03;
    // Global normalisation target mean (0 = off).
    double vt_normalisation = 0.0;
    // Patch normalisation half-size p (0 = off) and the std below which a
    // cell is set to 0.5.
    int vt_patch_normalise = 0;
    double vt_min_patch_normalisation_std = 0.0;
    // 1 = panoramic camera: circular matching that yields a relative heading.
    int vt_panoramic = 0;

    // --- ours ---
    // Capacity of the template arena, allocated at start-up. When it is full
    // no template is created: the frame is assigned its best match (see
    // docs/configuration.md, "When an arena is full").
    std::uint32_t vt_max_templates = 20000;
    // Threads that match a frame against the stored templates: 1 = the
    // calling thread only; N > 1 = the caller plus N - 1 workers started with
    // the LocalView, each searching a fixed contiguous share of the store;
    // 0 = one per core (std::thread::hardware_concurrency). The result is
    // identical to one thread's, bit for bit (see docs/configuration.md).
    int vt_match_threads = 1;
    // vt_match_threshold for a view matched against a peer's templates when
    // merging: the evidence for a merge, the joins it adds and the meetings
    // after it (0 = vt_match_threshold). Another robot's camera and light
    // raise the error of its views of the very place: under the iRat's 0.03
    // (simulated `roads`) the robots' views of their shared streets matched
    // at 0.030 to 0.043 at best on three seeds of 24, which never merged. The
    // robot's own views are still matched under vt_match_threshold.
    double vt_peer_match_threshold = 0.0;
};

// The threshold a view's match against a peer's template is held to when
// merging (vt_peer_match_threshold, else vt_match_threshold).
inline double peer_match_threshold(const LocalViewParams& lv) {
    return lv.vt_peer_match_threshold > 0.0 ? lv.vt_peer_match_threshold : lv.vt_match_threshold;
}

// Most threads vt_match_threads may ask for.
inline constexpr int kMaxMatchThreads = 64;

// Pose cell network ([ratslam] section).
struct PoseCellParams {
    int pc_dim_xy = 21;
    int pc_dim_th = 36;
    int pc_w_e_dim = 7;
    int pc_w_i_dim = 5;
    double pc_w_e_var = 1.0;
    double pc_w_i_var = 2.0;
    double pc_global_inhib = 0.00002;
    double vt_active_decay = 1.0;
    double pc_vt_inject_energy = 0.15;
    double pc_vt_restore = 0.05;
    double pc_cell_x_size = 1.0;
    double exp_delta_pc_threshold = 2.0;

    // --- ours ---
    // The newest templates a robot created itself do not inject energy, so a
    // robot does not relocalise onto what it has just seen. OpenRatSLAM
    // hard-codes 10 (and wraps an unsigned subtraction below 10 templates).
    int pc_vt_no_inject_newest = 10;
};

// Experience map ([ratslam] section).
struct ExperienceMapParams {
    double exp_correction = 0.5;
    int exp_loops = 10;
    double exp_initial_em_deg = 90.0;

    // --- ours ---
    std::uint32_t exp_max_experiences = 40000;
    std::uint32_t exp_max_links = 80000;
    // Loop-closure gate: a closure is refused (a new experience is made
    // instead) when the map correction it implies, the distance between where
    // the robot dead-reckons itself in the map and the matched experience, is
    // larger than exp_closure_gate_m + exp_closure_gate_per_m * the distance
    // travelled since the robot was last on known ground (its last closure or
    // a step onto an already linked experience). Odometry drift grows with the
    // distance travelled, so a correction beyond that bound is an aliased
    // match. 0 for exp_closure_gate_m turns the gate off (OpenRatSLAM).
    double exp_closure_gate_m = 0.0;
    double exp_closure_gate_per_m = 0.1;
    // A switch onto a known experience (a loop closure or a step along known
    // ground) waits up to this many frames while the matched template's view
    // error keeps falling, and is made at the frame it matched best; a view
    // that matches the current experience's own template best meanwhile
    // drops it. A view matches on approach, before the robot is where it was
    // learned, so switching at the first match puts the robot, and a
    // closure's link, short of the place (lab: 0.22 m median). 0 switches at
    // the first match (OpenRatSLAM). The default waits: see
    // docs/configuration.md for what it does to one robot's and to the merged
    // maps.
    int exp_settle_frames = 10;
    // A waiting switch ends once this many frames in a row have matched its
    // template no better than its best, while that template still matches
    // the view best (a frame that another template matches best ends it at
    // once: the robot has passed the place). A view's error does not fall
    // smoothly as the robot comes up to the place (lab seed 1: 0.0442, then
    // 0.0453, then down to 0 eight frames on), so ending at the first frame
    // that is no better (1) makes many switches early.
    int exp_settle_patience_frames = 5;
    // A waiting switch onto one of the robot's own templates whose best view
    // error is still at least this is doubtful: a view seen from well short of
    // its place, along the camera's axis, matches poorly all the way (lab: a
    // closure at 0.055 stood 1 m short; the robot's own views at the place
    // match below 0.035). A doubtful wait is not ended by exp_settle_frames or
    // the patience while its template still matches the view best, and it is
    // dropped (no switch) when the view turns novel or another template
    // matches best that the target experience does not lead to. A peer's
    // templates are never doubtful: another camera's lighting raises every
    // error. 0 turns it off (OpenRatSLAM). Depends on the environment like
    // vt_match_threshold: see docs/configuration.md.
    double exp_doubtful_match = 0.0;
    // A waiting switch onto a peer's experience, made while the robot stands
    // on another experience of that same peer, is dropped (no switch) when
    // the robot's dead-reckoned pose at its best match lies more than this
    // (metres) from the target in the map: the peer's own map relates its two
    // places, so the robot saw the view from short of (or past) the place. A
    // peer's view errors cannot tell (its lighting raises them all), so its
    // map does (lab: robot B on A's place, 0.10 m on from it, matched A's
    // start 1.25 m ahead). 0 turns it off.
    double exp_doubtful_peer_m = 0.6;
    // While the view still matches the current experience's own template best,
    // the robot stays on that experience however far its pose cells move
    // (1), instead of making another experience of the same template where it
    // has got to (0, OpenRatSLAM). A view matches along a stretch of the
    // route (lab: up to 0.9 m), so OpenRatSLAM gives one view several
    // experiences along it, and a later closure through that view lands on
    // whichever is nearest in pose-cell space, up to the stretch's length
    // from where the view was learned. See docs/configuration.md.
    int exp_stay_on_same_view = 1;
    // 1: a switch along a link the map has, onto an experience made where
    // its view was first seen rather than where it was learned, leaves the
    // robot as far past that experience as its odometry says it has come
    // (a forward camera sees a view from a stretch short of its place; lab
    // over 24 seeds, each robot its own wheels: one robot 0.084 -> 0.076 m).
    // 0, and any panoramic camera: the robot is put on the experience, as
    // OpenRatSLAM does. See docs/configuration.md.
    int exp_step_keeps_travel = 1;
    // Most link updates one frame's relaxation makes (0 = no limit). While
    // exp_loops x links fits, a frame relaxes exactly as OpenRatSLAM does;
    // beyond that, each frame continues the same link-order sweeps for this
    // many updates from where the previous frame stopped, so the per-frame
    // cost stays bounded as the map grows (see docs/configuration.md).
    std::uint32_t exp_relax_max_updates = 100000;
    // The correction rate of a link between two robots' experiences (a merge's
    // join, or a closure onto a place a peer learned), where exp_correction
    // is that of a robot's own links. Such a link says "the same place"
    // because two views matched, which places it only to within the spacing
    // of the experiences (lab: 0.09 m RMS, 4 degrees, where a robot's own
    // odometric link is off by 0.012 m); an overlap adds one per shared place,
    // so at full rate they outweigh the odometry that gives each part its
    // shape. Half the default exp_correction did best over the fleet
    // scenarios (docs/fleet.md); set equal to exp_correction, every link is
    // relaxed at OpenRatSLAM's single rate.
    double exp_peer_correction = 0.25;
    // 1: a join between two robots' experiences (a merge's, or a meeting's
    // after it) faces back by the turn between the two views: for a forward
    // camera its match's column shift as a heading (LocalView::forward_turn).
    // 0: a forward camera's joins face 0, as the thesis's join (eq. 3.23) and
    // OpenRatSLAM's forward match have it. A panoramic meeting's join faces
    // back by the match's relative heading either way. On lab's two robots
    // the joins' facing is truer and so are the maps; so are roads' with
    // each robot its own wheels. Its chains of five came out worse only with
    // the simulator's robots sharing one rotation bias (docs/fleet.md, "Which
    // way a join faces").
    int exp_join_view_turn = 1;
    // 1: a merge's join between two robots' experiences (add_consistent_joins,
    // add_closing_joins) spans where along the track the two views place one
    // experience from the other (along_track_offset). 0: every such join has
    // zero length (eq. 3.23).
    int exp_join_along_track = 1;
    // 1: a map at rest (a recording over, the offline merge, a fleet robot
    // whose map has settled) is solved by least squares (solve_pose_graph:
    // every link weighed by the sigmas below, all at once) after
    // relaxation, which moves every link by a fixed share of its
    // disagreement and weighs a robot's odometry and a join between robots
    // alike but for exp_peer_correction. 0: relaxation only (OpenRatSLAM).
    // The per-frame path always relaxes.
    int exp_solve_at_rest = 1;
    // How far a robot's own link (odometry) can be trusted, in position (m)
    // and facing (degrees), and a link between two robots' experiences (a
    // join: two views matched). Only their ratios matter. The robots' own
    // links on lab are off by 0.012 m RMS; the joins by 0.09 m, 4 degrees,
    // but their errors run together along a stretch (the same offset for a
    // whole overlap), so weighing them by that spread leaves each robot's
    // part on its own drift: the peer sigmas are tuned (docs/configuration.md).
    double exp_solve_sigma_m = 0.012;
    double exp_solve_sigma_deg = 0.6;
    double exp_solve_peer_sigma_m = 0.02;
    double exp_solve_peer_sigma_deg = 1.7;
};

// Visual odometry ([visual_odometry] section). Region bounds in input pixels,
// half-open; -1 as max = full size.
struct VisualOdometryParams {
    int vtrans_image_x_min = 0;
    int vtrans_image_x_max = -1;
    int vtrans_image_y_min = 0;
    int vtrans_image_y_max = -1;
    int vrot_image_x_min = 0;
    int vrot_image_x_max = -1;
    int vrot_image_y_min = 0;
    int vrot_image_y_max = -1;
    double camera_fov_deg = 50.0;
    double camera_hz = 10.0;
    double vtrans_scaling = 100.0;
    double vtrans_max = 20.0;
    // Beyond OpenRatSLAM: with a compass, the heading integrated from visual
    // odometry's turns moves this fraction per second towards the compass's
    // (CompassHeading; 0: off). Wheels are fused in the daemon instead
    // ([compass] fusion_gain_per_s).
    double compass_gain_per_s = 1.0;
};

struct Params {
    LocalViewParams lv;
    PoseCellParams pc;
    ExperienceMapParams em;
    VisualOdometryParams vo;
};

// What is wrong with a parameter set, if anything: the key and why.
struct ParamError {
    const char* key = nullptr;
    const char* message = nullptr;
    explicit operator bool() const { return key != nullptr; }
};

// Checks that the parameters are usable for images of the given size (the
// crop fits, the template fits the crop, kernels fit the network, capacities
// are at least 1, ...). Checks that do not depend on the image take size 0.
ParamError validate(const Params& p, int image_width, int image_height);

// The keys robots that share one structure must agree on: a peer's templates
// are matched as they are, and its template-to-pose-cell links are moved into
// our cells by a shift (f), so both need the same template and pose-cell
// geometry (the map file's header records the same, with the image size).
struct StructureKey {
    const char* name;
    double value;
};
inline constexpr std::size_t kStructureKeys = 6;
std::array<StructureKey, kStructureKeys> structure_keys(const Params& p);
// Their names, ", " between, for messages and usage texts.
std::string structure_key_names();
// The first of those keys on which two configurations differ, with both
// values; `name` is null when they agree on all.
struct StructureDifference {
    const char* name = nullptr;
    double a = 0.0, b = 0.0;
};
StructureDifference structure_difference(const Params& a, const Params& b);
// The same folded to 16 bits (FNV-1a over the values' bit patterns), which
// every datagram of the fleet's exchange carries: a peer whose tag differs has
// another geometry (or, one in 65536, the same tag by chance).
std::uint16_t structure_tag(const Params& p);

}  // namespace ratslam
