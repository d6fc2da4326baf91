// Simulated worlds: a 2-D floor plan of textured vertical wall segments (with a
// bottom and a top height), a textured floor and ceiling, and lighting.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ratslam::sim {

struct Vec2 {
    double x = 0.0;
    double y = 0.0;
};

inline Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
inline Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
inline Vec2 operator*(double s, Vec2 a) { return {s * a.x, s * a.y}; }
double dot(Vec2 a, Vec2 b);
double cross(Vec2 a, Vec2 b);
double norm(Vec2 a);

// A procedural texture: intensity in [0, 1] as a function of the surface
// coordinates (u, v) in metres. Fully determined by its fields.
struct Texture {
    enum class Kind {
        Noise,     // smooth value noise (two octaves)
        Stripes,   // vertical bars of period `period_u`, plus light noise
        Checker,   // checkerboard of period_u x period_v
        Bricks,    // rows of staggered bricks with dark mortar
        Poster,    // landmark: noise background with a bold shape (circle/bars)
        Tiles,     // floor tiles: noise with dark grout lines
        Uniform,   // flat shade with faint noise
    };
    Kind kind = Kind::Noise;
    std::uint64_t seed = 0;
    double base = 0.5;      // mean intensity
    double contrast = 0.3;  // amplitude of the pattern
    double period_u = 0.5;  // feature size along u (m)
    double period_v = 0.5;  // feature size along v (m)
    double param = 0.0;     // kind-specific (Poster: shape selector)

    double eval(double u, double v) const;
};

// A vertical wall panel between two floor points. Two-sided.
struct Segment {
    Vec2 a;
    Vec2 b;
    double bottom = 0.0;  // m above the floor
    double top = 2.5;     // m above the floor
    int texture = 0;      // index into World::textures
    double u0 = 0.0;      // texture u at `a` (u grows towards `b`)
};

// Lighting of one run: I = gain * albedo * (1 + spatial) * wall_shade + offset.
struct Lighting {
    double gain = 1.0;
    double offset = 0.0;
    double spatial_amp = 0.0;  // amplitude of the smooth spatial variation
    double kx = 0.5, ky = 0.5;  // spatial frequencies (rad/m)
    double phase_x = 0.0, phase_y = 0.0;
    double light_dir = 0.0;    // direction of the in-plane light (rad)
    double directional = 0.2;  // 0 = walls shaded equally whatever their orientation

    // Random lighting for one run, drawn from the seed (variation 0 = neutral).
    static Lighting random(std::uint64_t seed, double variation);
    double factor(double x, double y) const;
};

struct World {
    std::string name;
    std::vector<Segment> segments;
    std::vector<Texture> textures;
    int floor_texture = -1;    // -1 = flat floor_shade
    int ceiling_texture = -1;  // -1 = flat ceiling_shade
    double floor_shade = 0.35;
    double ceiling_shade = 0.8;
    double ceiling_height = 2.5;
    bool has_ceiling = true;  // false: open sky of ceiling_shade

    int add_texture(const Texture& t);
    // A straight wall from a to b, split into panels of about `panel` metres,
    // each with its own texture from `textures` (cycled in order).
    void add_wall(Vec2 a, Vec2 b, const std::vector<int>& textures, double panel,
                  double bottom, double top);
    // Axis-aligned box obstacle (four faces) with one texture per face
    // (south, east, north, west; cycled if fewer are given).
    void add_box(Vec2 min, Vec2 max, const std::vector<int>& face_textures, double bottom,
                 double top);
    // Closest intersection of the ray p + t*dir (t > 0) with a segment whose
    // height interval contains `height`; returns t or a negative number.
    double cast(Vec2 p, Vec2 dir, double height) const;
    // True if the straight move from p to q crosses a wall whose bottom is
    // below `height` (used to check routes).
    bool blocked(Vec2 p, Vec2 q, double height) const;
};

}  // namespace ratslam::sim
