#include "ratslam_sim/scenarios.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <system_error>

#include <sys/stat.h>

#include "ratslam_sim/rng.hpp"

namespace fs = std::filesystem;

namespace ratslam::sim {

// ---------------------------------------------------------------------------
// RatSLAM parameters per scenario: THE place to tune what goes into config.ini.
// exp_initial_em_deg is not here: it is each robot's true initial heading.
// ---------------------------------------------------------------------------
namespace {
constexpr RatslamTuning kTuning[] = {
    // scenario   crop x_min,x_max,y_min,y_max  tmpl x,y  shift step  thresh  peer   pano  norm  patch  dim  cell  dpc  inject  decay  loops  gate m, per m  doubt  peer corr  turn  vtrans_scaling
    {"loop",      0, 64, 0, 48,                 32, 12,   4, 1,       0.06,   0,     0,    0.4,  0,     30,  0.5,  2.0, 0.15,   0,     20,    0.0, 0.0,      0.036, 0,         0,     44},
    // A peer's panoramic views match a little worse than the robot's own (its
    // lighting): at 0.06 seed 5's offline merge found no run (B's templates
    // along A's arc matched A's in order, but at 0.060 to 0.064 between runs
    // of 3 and 4 within it). 0.066 merges every seed in every mode; of the
    // 24 offline maps 13 came out truer and 1 worse, of the fleet's the same
    // (docs/configuration.md, vt_peer_match_threshold).
    // A template matched frame after frame injects on about five of them
    // instead of the first only (vt_active_decay 0.5): the pose cells, which
    // lag their odometry, come back to a place of a lap before a little
    // further than one injection pulls them. With each robot its own wheels,
    // 24 seeds: sequential / offline / fleet 0.058 / 0.037 / 0.047 ->
    // 0.042 / 0.036 / 0.038 m; with shared wheels within 0.001 m. lab's
    // forward views, seen from short of their place, pull the packet ahead
    // (shared wheels: within 10% on 20 / 21 / 20 -> 17 / 21 / 18 seeds), so it
    // keeps OpenRatSLAM's 1.0 (docs/fleet.md, "Each robot its own wheels").
    {"circle",    0, 120, 0, 24,                60, 12,   4, 1,       0.06,   0.066, 1,    0.4,  0,     30,  0.5,  2.0, 0.15,   0.5,   20,    0.0, 0.0,      0.036, 0,         0,     24},
    // A forward camera sees a view of the lab from well short of its place:
    // the joins between the robots' experiences are off by 0.12 to 0.15 m RMS
    // against the ground truth (circle and roads 0.06 to 0.10 m), so they are
    // relaxed at 0.15 instead of 0.25. Over 24 seeds within 10% of the single
    // robot 17 / 19 / 20 -> 21 / 22 / 20 (sequential / offline / fleet), every
    // mode's mean truer (docs/configuration.md, exp_peer_correction).
    // Its joins face back by the turn between the two robots' views: their
    // facing 3.8 -> 0.8 degrees RMS off the ground truth (offline), every
    // mode's mean truer, A's part corrected on 13 / 15 / 15 seeds instead of
    // 12 / 13 / 10 (docs/fleet.md, "Which way a join faces").
    {"lab",       0, 64, 0, 48,                 32, 12,   4, 1,       0.06,   0,     0,    0.4,  0,     30,  0.5,  2.0, 0.15,   0,     20,    0.0, 0.0,      0.036, 0.15,      1,     44},
    // Outdoors the robot's own views of the very place match at up to the
    // threshold (0.03): no match of its own is doubtful there. A peer's views
    // of it match worse (its lighting): at 0.03 seeds 2, 5 and 7 of 24 never
    // merged; 0.05 merges all 24, at 0.06 some streets alias (see
    // docs/configuration.md, vt_peer_match_threshold).
    {"roads",     0, 64, 0, 48,                 32, 12,   4, 1,       0.03,   0.05,  0,    0.4,  0,     30,  0.6,  2.0, 0.15,   0,     20,    0.0, 0.0,      0.0,   0,         0,     39},
    // The corridors repeat every 3 m: without the gate, views 3 m (or a half
    // ring) away close loops that odometry cannot have drifted into.
    // No doubtful matches: its repeated views make "another template matches
    // best" the rule, not a sign of a wrong match (at 0.036 seed 1's single
    // robot went 0.97 -> 4.35 m).
    {"aliased",   0, 64, 0, 48,                 32, 12,   4, 1,       0.06,   0,     0,    0.4,  0,     30,  0.8,  2.0, 0.15,   0,     20,    0.5, 0.15,     0.0,   0,         0,     30},
};
// vtrans_scaling: the median of `ratslam calibrate-vo` over robots A and B of
// seeds 1 to 24 (loop: its robots of seeds 1 to 6) at the default 100; each
// recording's own fit lies within about 35% of it (its lighting and scenes).

constexpr double kPi = 3.141592653589793;
constexpr double kDeg = kPi / 180.0;

// Default noise of the simulated wheel odometry and compass.
OdometryNoise default_odometry() {
    OdometryNoise n;
    n.vtrans_scale = 0.03;
    n.vtrans_sigma = 0.01;
    n.vrot_scale = 0.0;
    n.vrot_bias = 0.02;
    n.vrot_sigma = 0.01;
    return n;
}

CompassNoise default_compass() {
    CompassNoise c;
    c.sigma = 0.05;
    return c;
}

CameraModel forward_camera() { return CameraModel::forward(64, 48, 75.0 * kDeg); }
CameraModel panoramic_camera() { return CameraModel::panorama(120, 24, 40.0 * kDeg); }

// --- texture helpers --------------------------------------------------------

int random_surface(World& w, Rng& rng) {
    Texture t;
    t.seed = rng.next_u64();
    const auto k = rng.below(4);
    t.base = rng.uniform(0.3, 0.7);
    t.contrast = rng.uniform(0.15, 0.3);
    switch (k) {
        case 0:
            t.kind = Texture::Kind::Noise;
            t.period_u = rng.uniform(0.2, 0.6);
            t.period_v = rng.uniform(0.2, 0.6);
            t.contrast = rng.uniform(0.25, 0.4);
            break;
        case 1:
            t.kind = Texture::Kind::Stripes;
            t.period_u = rng.uniform(0.12, 0.35);
            break;
        case 2:
            t.kind = Texture::Kind::Checker;
            t.period_u = rng.uniform(0.25, 0.6);
            t.period_v = rng.uniform(0.25, 0.6);
            break;
        default:
            t.kind = Texture::Kind::Bricks;
            t.period_u = rng.uniform(0.3, 0.5);
            t.period_v = rng.uniform(0.12, 0.25);
            break;
    }
    return w.add_texture(t);
}

std::vector<int> random_palette(World& w, Rng& rng, int n) {
    std::vector<int> p;
    for (int i = 0; i < n; ++i) p.push_back(random_surface(w, rng));
    return p;
}

int poster(World& w, Rng& rng, int shape, double panel_width) {
    Texture t;
    t.kind = Texture::Kind::Poster;
    t.seed = rng.next_u64();
    t.base = rng.uniform(0.4, 0.6);
    t.contrast = 0.85;
    t.period_u = panel_width;
    t.period_v = 1.1;
    t.param = shape;
    return w.add_texture(t);
}

int panel_count(Vec2 a, Vec2 b, double panel) {
    return std::max(1, static_cast<int>(std::lround(norm(b - a) / panel)));
}

// A wall with a random palette texture per panel, some panels replaced by landmarks.
void textured_wall(World& w, Rng& rng, Vec2 a, Vec2 b, const std::vector<int>& palette,
                   double panel, double top, const std::map<int, int>& landmarks = {}) {
    const int n = panel_count(a, b, panel);
    std::vector<int> tex;
    for (int i = 0; i < n; ++i) {
        const auto it = landmarks.find(i);
        tex.push_back(it != landmarks.end() ? it->second
                                            : palette[static_cast<std::size_t>(rng.below(palette.size()))]);
    }
    w.add_wall(a, b, tex, panel, 0.0, top);
}

void standard_floor_ceiling(World& w, Rng& rng, double ceiling_height) {
    Texture floor;
    floor.kind = Texture::Kind::Tiles;
    floor.seed = rng.next_u64();
    floor.base = 0.3;
    floor.contrast = 0.12;
    floor.period_u = 0.5;
    floor.period_v = 0.5;
    w.floor_texture = w.add_texture(floor);
    Texture ceil;
    ceil.kind = Texture::Kind::Uniform;
    ceil.seed = rng.next_u64();
    ceil.base = 0.82;
    ceil.contrast = 0.1;
    ceil.period_u = 1.0;
    ceil.period_v = 1.0;
    w.ceiling_texture = w.add_texture(ceil);
    w.ceiling_height = ceiling_height;
}

// Rectangle room, walls traversed counter-clockwise.
void room(World& w, Rng& rng, double x0, double y0, double x1, double y1, const std::vector<int>& palette,
          double panel, double top, const std::map<int, std::map<int, int>>& landmarks_per_wall) {
    const Vec2 c[4] = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
    for (int i = 0; i < 4; ++i) {
        const auto it = landmarks_per_wall.find(i);
        textured_wall(w, rng, c[i], c[(i + 1) % 4], palette, panel, top,
                      it != landmarks_per_wall.end() ? it->second : std::map<int, int>{});
    }
}

void add_textured_box(World& w, Rng& rng, Vec2 mn, Vec2 mx, double top) {
    std::vector<int> faces;
    for (int i = 0; i < 4; ++i) faces.push_back(random_surface(w, rng));
    w.add_box(mn, mx, faces, 0.0, top);
}

// --- run helpers -------------------------------------------------------------

RobotRun make_run(const std::string& name, Route route, std::uint64_t seed, const std::string& what) {
    RobotRun r;
    r.name = name;
    r.route = std::move(route);
    r.odometry = default_odometry();
    r.compass = default_compass();
    r.seed = derive_seed(seed, tag_hash(("run:" + name).c_str()));
    r.lighting = Lighting::random(derive_seed(seed, tag_hash(("light:" + name).c_str())), 1.0);
    r.description = what;
    return r;
}

std::vector<Vec2> repeat(const std::vector<Vec2>& lap, int times) {
    // `lap` starts and ends at the same point.
    std::vector<Vec2> out = {lap.front()};
    for (int k = 0; k < times; ++k)
        for (std::size_t i = 1; i < lap.size(); ++i) out.push_back(lap[i]);
    return out;
}

std::vector<Vec2> concat(std::vector<Vec2> a, const std::vector<Vec2>& b) {
    for (const Vec2& p : b)
        if (a.empty() || norm(p - a.back()) > 1e-9) a.push_back(p);
    return a;
}

// --- scenarios -----------------------------------------------------------------

void build_loop(Scenario& sc) {
    Rng rng(derive_seed(sc.seed, tag_hash("world:loop")));
    World& w = sc.world;
    w.name = "loop room 8 x 6 m";
    standard_floor_ceiling(w, rng, 2.5);
    const auto palette = random_palette(w, rng, 8);
    const int l0 = poster(w, rng, 0, 1.0);
    const int l1 = poster(w, rng, 2, 1.0);
    const int l2 = poster(w, rng, 4, 1.0);
    const int l3 = poster(w, rng, 3, 1.0);
    room(w, rng, 0, 0, 8, 6, palette, 1.0, 2.5, {{0, {{2, l0}}}, {1, {{3, l1}}}, {2, {{5, l2}}}, {3, {{1, l3}}}});
    add_textured_box(w, rng, {3.5, 2.7}, {4.5, 3.3}, 1.2);  // central cabinet
    sc.camera = forward_camera();

    const std::vector<Vec2> lap = {{4.0, 0.7}, {7.3, 0.7}, {7.3, 5.3}, {0.7, 5.3}, {0.7, 0.7}, {4.0, 0.7}};
    sc.runs.push_back(make_run("A", Route::from_waypoints(repeat(lap, 3), 0.7), sc.seed,
                               "three counter-clockwise laps of a rounded-rectangle loop (6.6 x 4.6 m) "
                               "around the room, starting mid south side heading east"));
}

void build_circle(Scenario& sc) {
    Rng rng(derive_seed(sc.seed, tag_hash("world:circle")));
    World& w = sc.world;
    w.name = "virtual room 10 x 8 m with an elliptic track";
    standard_floor_ceiling(w, rng, 2.5);
    const auto palette = random_palette(w, rng, 10);
    std::map<int, std::map<int, int>> lm;
    lm[0][3] = poster(w, rng, 0, 1.25);
    lm[1][2] = poster(w, rng, 1, 1.33);
    lm[2][5] = poster(w, rng, 2, 1.25);
    lm[3][4] = poster(w, rng, 5, 1.33);
    room(w, rng, 0, 0, 10, 8, palette, 1.25, 2.5, lm);
    add_textured_box(w, rng, {4.5, 3.7}, {5.5, 4.3}, 1.5);  // central block inside the ellipse
    const Vec2 pillars[] = {{1, 1}, {9, 1}, {9, 7}, {1, 7}, {5, 0.9}, {5, 7.1}};
    for (const Vec2& p : pillars) add_textured_box(w, rng, {p.x - 0.25, p.y - 0.25}, {p.x + 0.25, p.y + 0.25}, 2.5);
    sc.camera = panoramic_camera();

    const Vec2 c{5.0, 4.0};
    const double a = 3.0, b = 2.0;
    const double a_from = -0.5 * kPi;
    const double a_to = a_from + 0.6 * 2.0 * kPi;
    const double b_from = a_to + 0.12;  // B starts just ahead of where A stopped
    const double b_to = b_from + 2.0 * 2.0 * kPi;
    sc.runs.push_back(make_run("A", Route::ellipse(c, a, b, a_from, a_to), sc.seed,
                               "60% of one counter-clockwise lap of the 6 x 4 m ellipse, from its south point"));
    sc.runs.push_back(make_run("B", Route::ellipse(c, a, b, b_from, b_to), sc.seed,
                               "starts just ahead of where A stopped and drives two full laps of the ellipse"));
    sc.runs.push_back(make_run("single", Route::ellipse(c, a, b, a_from, b_to), sc.seed,
                               "one robot driving A's route then B's as one continuous drive"));
}

void build_lab(Scenario& sc) {
    Rng rng(derive_seed(sc.seed, tag_hash("world:lab")));
    World& w = sc.world;
    w.name = "laboratory 10 x 6 m with two tables";
    standard_floor_ceiling(w, rng, 2.6);
    const auto palette = random_palette(w, rng, 10);
    std::map<int, std::map<int, int>> lm;
    lm[0][2] = poster(w, rng, 0, 1.0);
    lm[0][8] = poster(w, rng, 3, 1.0);
    lm[1][3] = poster(w, rng, 1, 1.0);
    lm[2][4] = poster(w, rng, 4, 1.0);
    lm[3][2] = poster(w, rng, 5, 1.0);
    room(w, rng, 0, 0, 10, 6, palette, 1.0, 2.6, lm);
    add_textured_box(w, rng, {2.7, 2.5}, {4.3, 3.5}, 0.75);  // table 1
    add_textured_box(w, rng, {5.7, 2.5}, {7.3, 3.5}, 0.75);  // table 2
    add_textured_box(w, rng, {0.0, 2.4}, {0.6, 3.6}, 1.6);   // shelf on the west wall
    add_textured_box(w, rng, {9.4, 0.0}, {10.0, 1.0}, 1.2);  // cabinet in the south-east corner
    sc.camera = forward_camera();

    const std::vector<Vec2> small = {{3.5, 1.7}, {5.0, 1.7}, {5.0, 4.3}, {1.9, 4.3}, {1.9, 1.7}, {3.5, 1.7}};
    const std::vector<Vec2> b_route = {{8.1, 3.0}, {8.1, 4.3}, {1.9, 4.3}, {1.9, 1.7}, {8.1, 1.7},
                                       {8.1, 3.0}, {8.1, 4.3}, {1.9, 4.3}, {1.9, 1.7}, {3.5, 1.7}};
    const std::vector<Vec2> a_route = repeat(small, 2);
    const double r = 0.5;
    sc.runs.push_back(make_run("A", Route::from_waypoints(a_route, r), sc.seed,
                               "two small turns around table 1 (counter-clockwise), starting and ending "
                               "at the small circle (3.5, 1.7)"));
    sc.runs.push_back(make_run("B", Route::from_waypoints(b_route, r), sc.seed,
                               "starts east of table 2 (never visited by A), drives one complete large "
                               "turn around both tables, then on to A's end point"));
    std::vector<Vec2> single = concat(a_route, {{8.1, 1.7}});
    single = concat(single, b_route);
    sc.runs.push_back(make_run("single", Route::from_waypoints(single, r), sc.seed,
                               "one robot driving A's route, then along the south side to B's start, then "
                               "B's route, as one continuous drive"));
}

void build_roads(Scenario& sc) {
    Rng rng(derive_seed(sc.seed, tag_hash("world:roads")));
    World& w = sc.world;
    w.name = "road network 10 x 8 m (3 x 3 intersections, four blocks), iRat-like arena";
    standard_floor_ceiling(w, rng, 3.0);
    w.floor_shade = 0.25;
    const auto palette = random_palette(w, rng, 12);
    const double top = 1.0;
    std::map<int, std::map<int, int>> lm;
    lm[0][2] = poster(w, rng, 0, 1.0);
    lm[1][5] = poster(w, rng, 1, 1.0);
    lm[2][6] = poster(w, rng, 2, 1.0);
    lm[3][1] = poster(w, rng, 3, 1.0);
    room(w, rng, 0.4, 0.4, 9.6, 7.6, palette, 1.0, top, lm);
    const double bx[2][2] = {{1.6, 4.4}, {5.6, 8.4}};
    const double by[2][2] = {{1.6, 3.4}, {4.6, 6.4}};
    int shape = 4;
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) {
            std::map<int, std::map<int, int>> blm;
            blm[(i + 2 * j) % 4][1] = poster(w, rng, shape++, 0.93);
            room(w, rng, bx[i][0], by[j][0], bx[i][1], by[j][1], palette, 0.93, top, blm);
        }
    sc.camera = forward_camera();
    sc.camera.mount_height = 0.2;

    auto node = [](int i, int j) { return Vec2{1.0 + 4.0 * i, 1.0 + 3.0 * j}; };
    // A tour over every road (no U-turns); the robots drive overlapping windows of it.
    const int tour[][2] = {{0, 0}, {1, 0}, {2, 0}, {2, 1}, {1, 1}, {0, 1}, {0, 0}, {1, 0},
                           {1, 1}, {1, 2}, {0, 2}, {0, 1}, {1, 1}, {2, 1}, {2, 2}, {1, 2}};
    auto window = [&](int from, int to) {
        std::vector<Vec2> p;
        for (int k = from; k <= to; ++k) p.push_back(node(tour[k][0], tour[k][1]));
        return p;
    };
    const double r = 0.45;
    const int windows[5][2] = {{0, 4}, {3, 7}, {6, 10}, {9, 13}, {11, 15}};
    const char* names[5] = {"A", "B", "C", "D", "E"};
    for (int k = 0; k < 5; ++k) {
        char what[160];
        std::snprintf(what, sizeof what,
                      "drives legs %d..%d of the road tour%s", windows[k][0], windows[k][1],
                      k == 0 ? "" : ", starting over the last leg(s) of its predecessor");
        sc.runs.push_back(make_run(names[k], Route::from_waypoints(window(windows[k][0], windows[k][1]), r),
                                   sc.seed, what));
    }
    sc.runs.push_back(make_run("single", Route::from_waypoints(window(0, 15), r), sc.seed,
                               "one robot driving the whole tour (A's, then B's, ... E's new legs) in one go"));
}

void build_aliased(Scenario& sc) {
    Rng rng(derive_seed(sc.seed, tag_hash("world:aliased")));
    World& w = sc.world;
    w.name = "ring corridor 12 x 6 m, 1 m wide, with repeated wall textures";
    standard_floor_ceiling(w, rng, 2.4);
    // A near-uniform floor so that it does not break the repetition.
    w.textures[static_cast<std::size_t>(w.floor_texture)].kind = Texture::Kind::Uniform;
    w.textures[static_cast<std::size_t>(w.floor_texture)].contrast = 0.05;
    const auto palette = random_palette(w, rng, 3);
    // One distinct poster on each outer wall, as a building has a few distinct
    // places (a notice board, a fire door) among its identical corridors.
    int landmark[4];
    for (int& l : landmark) l = poster(w, rng, 0, 1.0);
    // Walls traversed counter-clockwise with the same periodic panel sequence, so
    // that between the posters the corridors repeat every 3 m.
    auto ring = [&](double x0, double y0, double x1, double y1, bool with_landmark) {
        const Vec2 c[4] = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
        for (int i = 0; i < 4; ++i) {
            const int n = panel_count(c[i], c[(i + 1) % 4], 1.0);
            std::vector<int> tex;
            for (int k = 0; k < n; ++k) tex.push_back(palette[static_cast<std::size_t>(k % 3)]);
            if (with_landmark) tex[static_cast<std::size_t>(n / 2 + 2)] = landmark[i];
            w.add_wall(c[i], c[(i + 1) % 4], tex, 1.0, 0.0, 2.4);
        }
    };
    ring(0, 0, 12, 6, true);
    ring(1, 1, 11, 5, false);
    sc.camera = forward_camera();

    const double r = 0.4;
    const std::vector<Vec2> a_route = {{6.0, 0.5}, {11.5, 0.5}, {11.5, 5.5}, {0.5, 5.5}, {0.5, 0.5},
                                       {6.0, 0.5}, {11.5, 0.5}, {11.5, 3.0}};
    const std::vector<Vec2> b_route = {{11.5, 3.0}, {11.5, 5.5}, {0.5, 5.5}, {0.5, 0.5}, {11.5, 0.5}, {11.5, 3.0}};
    sc.runs.push_back(make_run("A", Route::from_waypoints(a_route, r), sc.seed,
                               "one and a quarter counter-clockwise laps of the ring corridor from mid south"));
    sc.runs.push_back(make_run("B", Route::from_waypoints(b_route, r), sc.seed,
                               "starts where A stopped (east corridor) and drives one full lap"));
    sc.runs.push_back(make_run("single", Route::from_waypoints(concat(a_route, b_route), r), sc.seed,
                               "one robot driving A's route then B's as one continuous drive"));
}

struct ScenarioEntry {
    const char* name;
    const char* description;
    void (*build)(Scenario&);
};

constexpr ScenarioEntry kScenarios[] = {
    {"loop", "rectangular 8 x 6 m room, one robot, three laps of a rounded-rectangle loop, forward camera",
     build_loop},
    {"circle", "elliptic track (thesis fig. 13), panoramic camera; A drives 60% of a lap, B two laps",
     build_circle},
    {"lab", "laboratory with two tables (thesis fig. 14); A two small turns, B one large turn", build_lab},
    {"roads", "iRat-like road network (thesis fig. 15); five robots A..E on overlapping parts", build_roads},
    {"aliased", "ring corridor with repeated textures (perceptual aliasing); robots A and B", build_aliased},
};

std::string fmt(const char* f, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, f, v);
    return buf;
}

double route_distance(const std::vector<Sample>& s) {
    double d = 0.0;
    for (std::size_t i = 1; i < s.size(); ++i) d += std::hypot(s[i].x - s[i - 1].x, s[i].y - s[i - 1].y);
    return d;
}

std::string source_md(const Scenario& sc, const RobotRun& run, const Dataset& ds) {
    const auto& s = ds.samples;
    const CameraModel& cam = sc.camera;
    std::string o;
    o += "# Simulated dataset: scenario `" + sc.name + "`, robot `" + run.name + "`\n\n";
    o += "Generated by `ratslam sim " + sc.name + " --seed " + std::to_string(sc.seed) +
         "` (ratslam_sim). Deterministic: the same scenario and seed give the same bytes.\n\n";
    o += "- Scenario: " + sc.description + "\n";
    o += "- World: " + sc.world.name + "\n";
    o += "- Robot " + run.name + ": " + run.description + "\n";
    o += "- Seed: " + std::to_string(sc.seed) + "\n";
    o += "- Frames: " + std::to_string(s.size()) + " at " + fmt("%g", run.robot.frame_rate) + " Hz (t = 0 .. " +
         fmt("%.1f", s.empty() ? 0.0 : s.back().t) + " s); route " + fmt("%.2f", run.route.length()) +
         " m, driven " + fmt("%.2f", route_distance(s)) + " m\n";
    if (!s.empty())
        o += "- Start pose: x " + fmt("%.3f", s.front().x) + " m, y " + fmt("%.3f", s.front().y) + " m, th " +
             fmt("%.1f", s.front().th / kDeg) + " deg; end: x " + fmt("%.3f", s.back().x) + ", y " +
             fmt("%.3f", s.back().y) + "\n";
    if (cam.panoramic)
        o += "- Camera: panoramic 360 deg, " + std::to_string(cam.width) + " x " + std::to_string(cam.height) +
             " px, vertical fov " + fmt("%.0f", cam.vfov / kDeg) + " deg";
    else
        o += "- Camera: forward, " + std::to_string(cam.width) + " x " + std::to_string(cam.height) +
             " px, horizontal fov " + fmt("%.0f", cam.hfov / kDeg) + " deg";
    o += ", mounted " + fmt("%.2f", cam.mount_height) + " m above the floor, pixel noise std " +
         fmt("%.3f", cam.pixel_noise) + "\n";
    o += "- Robot limits: speed " + fmt("%.2f", run.robot.max_speed) + " m/s, turn rate " +
         fmt("%.2f", run.robot.max_turn_rate) + " rad/s\n";
    o += "- Odometry noise: vtrans scale error " + fmt("%+.3f", run.odometry.vtrans_scale) + ", vtrans std " +
         fmt("%.3f", run.odometry.vtrans_sigma) + " m/s, vrot bias " + fmt("%+.3f", run.odometry.vrot_bias) +
         " rad/s, vrot std " + fmt("%.3f", run.odometry.vrot_sigma) + " rad/s\n";
    o += "- Compass (compass.csv, t,heading): noise std " + fmt("%.3f", run.compass.sigma) + " rad";
    // Only a biased compass says so: the built-in datasets' bytes stay as they were.
    if (run.compass.bias != 0.0) o += ", bias " + fmt("%+.4f", run.compass.bias) + " rad";
    o += "\n";
    o += "- Lighting: gain " + fmt("%.3f", run.lighting.gain) + ", offset " + fmt("%+.3f", run.lighting.offset) +
         ", spatial variation " + fmt("%.3f", run.lighting.spatial_amp) + "\n";
    o += "- Files: frames/NNNNNN.pgm, odometry.csv (t,vtrans,vrot), groundtruth.csv (t,x,y,th; world frame, "
         "metres, radians), compass.csv, config.ini (RatSLAM parameters)\n";
    return o;
}

}  // namespace

const RatslamTuning* tuning_for(const std::string& scenario) {
    for (const RatslamTuning& t : kTuning)
        if (scenario == t.scenario) return &t;
    return nullptr;
}

std::string config_ini_text(const RatslamTuning& t, const CameraModel& camera, double initial_heading_rad) {
    // Visual odometry's section first, so that keys added at the end of the
    // file land in [ratslam]. Without camera_fov_deg visual odometry would
    // take the default 50 degrees for the simulated camera's 75 (or a
    // panorama's 360).
    std::string o = "[visual_odometry]\n";
    o += "camera_fov_deg=" + fmt("%.9g", std::round((camera.panoramic ? 2.0 * kPi : camera.hfov) / kDeg * 1e6) / 1e6) +
         "\nvtrans_scaling=" + fmt("%.9g", t.vtrans_scaling) + "\n\n[ratslam]\n";
    auto i = [&](const char* k, int v) { o += std::string(k) + "=" + std::to_string(v) + "\n"; };
    auto d = [&](const char* k, double v) { o += std::string(k) + "=" + fmt("%.9g", v) + "\n"; };
    i("image_crop_x_min", t.image_crop_x_min);
    i("image_crop_x_max", t.image_crop_x_max);
    i("image_crop_y_min", t.image_crop_y_min);
    i("image_crop_y_max", t.image_crop_y_max);
    i("template_x_size", t.template_x_size);
    i("template_y_size", t.template_y_size);
    i("vt_shift_match", t.vt_shift_match);
    i("vt_step_match", t.vt_step_match);
    d("vt_match_threshold", t.vt_match_threshold);
    if (t.vt_peer_match_threshold > 0.0) d("vt_peer_match_threshold", t.vt_peer_match_threshold);
    i("vt_panoramic", t.vt_panoramic);
    d("vt_normalisation", t.vt_normalisation);
    i("vt_patch_normalise", t.vt_patch_normalise);
    i("pc_dim_xy", t.pc_dim_xy);
    d("pc_cell_x_size", t.pc_cell_x_size);
    d("exp_delta_pc_threshold", t.exp_delta_pc_threshold);
    d("pc_vt_inject_energy", t.pc_vt_inject_energy);
    if (t.vt_active_decay > 0.0) d("vt_active_decay", t.vt_active_decay);
    i("exp_loops", t.exp_loops);
    if (t.exp_closure_gate_m > 0.0) {
        d("exp_closure_gate_m", t.exp_closure_gate_m);
        d("exp_closure_gate_per_m", t.exp_closure_gate_per_m);
    }
    if (t.exp_doubtful_match > 0.0) d("exp_doubtful_match", t.exp_doubtful_match);
    if (t.exp_peer_correction > 0.0) d("exp_peer_correction", t.exp_peer_correction);
    if (t.exp_join_view_turn != 0) i("exp_join_view_turn", t.exp_join_view_turn);
    d("exp_initial_em_deg", std::round(wrap_angle(initial_heading_rad) / kDeg * 1e6) / 1e6);
    return o;
}

std::vector<ScenarioInfo> list_scenarios() {
    std::vector<ScenarioInfo> out;
    for (const ScenarioEntry& e : kScenarios) out.push_back({e.name, e.description});
    return out;
}

bool build_scenario(const std::string& name, std::uint64_t seed, Scenario& out) {
    for (const ScenarioEntry& e : kScenarios) {
        if (name != e.name) continue;
        out = Scenario{};
        out.name = e.name;
        out.description = e.description;
        out.seed = seed;
        e.build(out);
        return true;
    }
    return false;
}

OdometryNoise own_wheels(const OdometryNoise& shared, std::uint64_t seed, const std::string& name) {
    Rng rng(derive_seed(seed, tag_hash(("wheels:" + name).c_str())));
    OdometryNoise own = shared;
    const double scale = std::fabs(shared.vtrans_scale), bias = std::fabs(shared.vrot_bias);
    own.vtrans_scale = rng.uniform(-scale, scale);
    own.vrot_bias = rng.uniform(-bias, bias);
    return own;
}

bool parse_wheels(const std::string& word, bool* own_wheels) {
    if (word != wheels_word(false) && word != wheels_word(true)) return false;
    *own_wheels = word == wheels_word(true);
    return true;
}

const char* wheels_word(bool own_wheels) { return own_wheels ? "own" : "shared"; }

bool apply_overrides(Scenario& sc, const RunOverrides& overrides, std::string* error) {
    auto find = [&](const std::string& name) -> RobotRun* {
        for (RobotRun& r : sc.runs)
            if (r.name == name) return &r;
        return nullptr;
    };
    for (const auto& bias : overrides.compass_bias) {
        if (find(bias.first) != nullptr) continue;
        if (error) {
            *error = "--compass-bias-deg: scenario '" + sc.name + "' has no robot '" + bias.first + "' (robots:";
            for (const RobotRun& r : sc.runs) *error += " " + r.name;
            *error += ")";
        }
        return false;
    }
    for (const auto& [name, bias] : overrides.compass_bias) find(name)->compass.bias = bias;
    if (overrides.own_wheels) {
        // The single robot on the first robot's wheels (RunOverrides::own_wheels).
        std::string first;
        for (const RobotRun& r : sc.runs)
            if (r.name != "single" && first.empty()) first = r.name;
        for (RobotRun& r : sc.runs) r.odometry = own_wheels(r.odometry, sc.seed, r.name == "single" ? first : r.name);
    }
    return true;
}

Dataset simulate_run(const Scenario& sc, const RobotRun& run) {
    Dataset ds;
    ds.samples = drive(run.route, run.robot, run.odometry, run.compass, run.seed);
    ds.frames.reserve(ds.samples.size());
    for (std::size_t i = 0; i < ds.samples.size(); ++i) {
        const Sample& s = ds.samples[i];
        ds.frames.push_back(render(sc.world, sc.camera, run.lighting, s.x, s.y, s.th,
                                   derive_seed(run.seed, 0x100000000ULL + i)));
    }
    if (const RatslamTuning* t = tuning_for(sc.name); t != nullptr && !ds.samples.empty())
        ds.config_ini = config_ini_text(*t, sc.camera, ds.samples.front().th);
    ds.source_md = source_md(sc, run, ds);
    return ds;
}

bool generate(const std::string& scenario, const std::string& out_dir, std::uint64_t seed,
              std::string* error, bool* unknown_scenario, const RunOverrides& overrides) {
    if (unknown_scenario) *unknown_scenario = false;
    Scenario sc;
    if (!build_scenario(scenario, seed, sc)) {
        if (unknown_scenario) *unknown_scenario = true;
        if (error) {
            *error = "unknown scenario '" + scenario + "' (known:";
            for (const ScenarioEntry& e : kScenarios) *error += std::string(" ") + e.name;
            *error += ")";
        }
        return false;
    }
    if (!apply_overrides(sc, overrides, error)) return false;
    if (out_dir.empty()) {
        if (error) *error = "empty output directory";
        return false;
    }
    std::error_code ec;
    if (fs::exists(out_dir, ec)) {
        if (!fs::is_directory(out_dir, ec)) {
            if (error) *error = out_dir + ": exists and is not a directory";
            return false;
        }
        if (!fs::is_empty(out_dir, ec) && !fs::exists(fs::path(out_dir) / "scenario.txt", ec)) {
            if (error)
                *error = out_dir + ": exists, is not empty and holds no scenario.txt; refusing to replace it";
            return false;
        }
    } else {
        const fs::path parent = fs::path(out_dir).lexically_normal().parent_path();
        if (!parent.empty()) {
            fs::create_directories(parent, ec);
            if (ec) {
                if (error) *error = parent.string() + ": cannot create directory: " + ec.message();
                return false;
            }
        }
    }

    const std::string tmp = temporary_sibling(out_dir);
    std::string err;
    auto fail = [&]() {
        fs::remove_all(tmp, ec);
        if (err.compare(0, tmp.size(), tmp) == 0) err = out_dir + err.substr(tmp.size());
        if (error) *error = err;
        return false;
    };
    if (::mkdir(tmp.c_str(), 0755) != 0) {
        err = tmp + ": cannot create directory";
        return fail();
    }
    std::string listing = "scenario=" + sc.name + "\nseed=" + std::to_string(seed) + "\ndescription=" +
                          sc.description + "\nworld=" + sc.world.name + "\ncamera=" +
                          (sc.camera.panoramic ? "panoramic " : "forward ") + std::to_string(sc.camera.width) +
                          "x" + std::to_string(sc.camera.height) + "\n";
    std::string robots;
    bool has_single = false;
    std::string per_run;
    for (const RobotRun& run : sc.runs) {
        if (run.name == "single") has_single = true;
        else robots += (robots.empty() ? "" : ",") + run.name;
        const Dataset ds = simulate_run(sc, run);
        if (!write_dataset_files(tmp + "/" + run.name, ds, &err)) return fail();
        const Sample& a = ds.samples.front();
        const Sample& b = ds.samples.back();
        per_run += run.name + ".frames=" + std::to_string(ds.samples.size()) + "\n";
        per_run += run.name + ".duration_s=" + fmt("%.9g", b.t) + "\n";
        per_run += run.name + ".length_m=" + fmt("%.3f", route_distance(ds.samples)) + "\n";
        per_run += run.name + ".start=" + fmt("%.4f", a.x) + "," + fmt("%.4f", a.y) + "," + fmt("%.4f", wrap_angle(a.th)) + "\n";
        per_run += run.name + ".end=" + fmt("%.4f", b.x) + "," + fmt("%.4f", b.y) + "," + fmt("%.4f", wrap_angle(b.th)) + "\n";
        per_run += run.name + ".description=" + run.description + "\n";
        if (run.compass.bias != 0.0) per_run += run.name + ".compass_bias_deg=" + fmt("%.9g", run.compass.bias / kDeg) + "\n";
        if (overrides.own_wheels)
            per_run += run.name + ".wheels=vtrans_scale " + fmt("%+.4f", run.odometry.vtrans_scale) + ", vrot_bias " +
                       fmt("%+.4f", run.odometry.vrot_bias) + " rad/s\n";
    }
    listing += "robots=" + robots + "\n";
    listing += std::string("single=") + (has_single ? "single" : "") + "\n";
    listing += per_run;
    if (!write_file_synced(tmp + "/scenario.txt", listing, &err)) return fail();
    if (!commit_directory(tmp, out_dir, &err)) return fail();
    return true;
}

}  // namespace ratslam::sim
