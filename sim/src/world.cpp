#include "ratslam_sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "ratslam_sim/rng.hpp"

namespace ratslam::sim {

double dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
double cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }
double norm(Vec2 a) { return std::sqrt(dot(a, a)); }

namespace {

constexpr double kTwoPi = 6.283185307179586;

// Lattice value in [0, 1) for integer coordinates.
double lattice(std::uint64_t seed, std::int64_t i, std::int64_t j) {
    std::uint64_t h = seed + static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ULL +
                      static_cast<std::uint64_t>(j) * 0xC2B2AE3D27D4EB4FULL;
    h = (h ^ (h >> 32)) * 0xD6E8FEB86659FD93ULL;
    h = (h ^ (h >> 32)) * 0xD6E8FEB86659FD93ULL;
    h ^= h >> 32;
    return static_cast<double>(h >> 11) * 0x1.0p-53;
}

// floor() without a libm call (values here are far inside the int64 range).
inline double ffloor(double x) {
    const double t = static_cast<double>(static_cast<std::int64_t>(x));
    return t > x ? t - 1.0 : t;
}

double smooth(double t) { return t * t * (3.0 - 2.0 * t); }

// Smooth value noise in [0, 1] with unit feature size.
double value_noise(std::uint64_t seed, double u, double v) {
    const double fu = ffloor(u);
    const double fv = ffloor(v);
    const auto i = static_cast<std::int64_t>(fu);
    const auto j = static_cast<std::int64_t>(fv);
    const double tu = smooth(u - fu);
    const double tv = smooth(v - fv);
    const double a = lattice(seed, i, j);
    const double b = lattice(seed, i + 1, j);
    const double c = lattice(seed, i, j + 1);
    const double d = lattice(seed, i + 1, j + 1);
    const double ab = a + (b - a) * tu;
    const double cd = c + (d - c) * tu;
    return ab + (cd - ab) * tv;
}

double fractal(std::uint64_t seed, double u, double v) {
    return 0.65 * value_noise(seed, u, v) + 0.35 * value_noise(seed + 1, 2.0 * u + 0.37, 2.0 * v + 0.71);
}

// Smooth periodic wave with period 2*pi and range [-1, 1], shaped like sin()
// but made of two parabolas (cheap, and the same bits on every libm).
double wave(double x) {
    double f = x / kTwoPi;
    f -= ffloor(f);                  // [0, 1)
    const double g = f < 0.5 ? f : f - 0.5;  // [0, 0.5)
    const double p = 16.0 * g * (0.5 - g);   // 0..1..0
    return f < 0.5 ? p : -p;
}

double clamp01(double x) { return x < 0.0 ? 0.0 : (x > 1.0 ? 1.0 : x); }

// Poster shapes in the unit square (du, dv in [0, 1]); true = foreground.
bool poster_shape(int shape, double du, double dv) {
    const double cu = du - 0.5;
    const double cv = dv - 0.5;
    switch (shape % 6) {
        case 0: return cu * cu + cv * cv < 0.16;                         // disc
        case 1: return static_cast<int>(ffloor(dv * 5.0)) % 2 == 0;  // horizontal bands
        case 2: return static_cast<int>(ffloor(du * 3.0)) % 2 == 0;  // thick vertical bars
        case 3: return static_cast<int>(ffloor((du + dv) * 3.0)) % 2 == 0;  // diagonal
        case 4: return std::fabs(cu) < 0.14 || std::fabs(cv) < 0.14;          // cross
        default: return dv < 1.0 - 2.0 * std::fabs(cu) && dv > 0.1;          // triangle
    }
}

}  // namespace

double Texture::eval(double u, double v) const {
    switch (kind) {
        case Kind::Noise:
            return clamp01(base + contrast * (2.0 * fractal(seed, u / period_u, v / period_v) - 1.0));
        case Kind::Stripes: {
            const double k = ffloor(u / period_u);
            const double h = lattice(seed, static_cast<std::int64_t>(k), 17);
            const double n = value_noise(seed + 7, u / 0.3, v / 0.3);
            return clamp01(base + contrast * (2.0 * h - 1.0) + 0.08 * (n - 0.5));
        }
        case Kind::Checker: {
            const auto i = static_cast<std::int64_t>(ffloor(u / period_u));
            const auto j = static_cast<std::int64_t>(ffloor(v / period_v));
            const double sgn = ((i + j) & 1) != 0 ? 1.0 : -1.0;
            const double n = value_noise(seed, u / 0.25, v / 0.25);
            return clamp01(base + contrast * sgn + 0.08 * (n - 0.5));
        }
        case Kind::Bricks: {
            const double rv = v / period_v;
            const double row = ffloor(rv);
            const double shift = (static_cast<std::int64_t>(row) & 1) != 0 ? 0.5 : 0.0;
            const double ru = u / period_u + shift;
            const double col = ffloor(ru);
            const double fu = ru - col;
            const double fv = rv - row;
            if (fu < 0.07 || fv < 0.12) return clamp01(base - contrast);
            const double h = lattice(seed, static_cast<std::int64_t>(col), static_cast<std::int64_t>(row));
            return clamp01(base + 0.6 * contrast * (2.0 * h - 1.0));
        }
        case Kind::Poster: {
            // Shape in u in [0.1, 0.9] * period_u, v in [0.35, 0.35 + period_v] m.
            const double du = (u / period_u - 0.1) / 0.8;
            const double dv = (v - 0.35) / period_v;
            const double bg = base + 0.15 * (2.0 * fractal(seed, u / 0.4, v / 0.4) - 1.0);
            if (du < 0.0 || du > 1.0 || dv < 0.0 || dv > 1.0) return clamp01(bg);
            const bool fg = poster_shape(static_cast<int>(param), du, dv);
            const double level = (seed & 1) != 0 ? (fg ? 0.92 : 0.08) : (fg ? 0.08 : 0.92);
            return clamp01(level * contrast + bg * (1.0 - contrast));
        }
        case Kind::Tiles: {
            const double ru = u / period_u;
            const double rv = v / period_v;
            const double fi = ffloor(ru);
            const double fj = ffloor(rv);
            if (ru - fi < 0.05 || rv - fj < 0.05) return clamp01(base - contrast);
            const double h = lattice(seed, static_cast<std::int64_t>(fi), static_cast<std::int64_t>(fj));
            const double n = value_noise(seed + 3, u / 0.2, v / 0.2);
            return clamp01(base + 0.5 * contrast * (2.0 * h - 1.0) + 0.06 * (n - 0.5));
        }
        case Kind::Uniform:
            return clamp01(base + contrast * (value_noise(seed, u / period_u, v / period_v) - 0.5));
    }
    return base;
}

Lighting Lighting::random(std::uint64_t seed, double variation) {
    Rng rng(seed);
    Lighting l;
    l.gain = 1.0 + variation * rng.uniform(-0.15, 0.15);
    l.offset = variation * rng.uniform(-0.04, 0.04);
    l.spatial_amp = variation * rng.uniform(0.05, 0.15);
    l.kx = rng.uniform(0.3, 0.8);
    l.ky = rng.uniform(0.3, 0.8);
    l.phase_x = rng.uniform(0.0, kTwoPi);
    l.phase_y = rng.uniform(0.0, kTwoPi);
    l.light_dir = rng.uniform(0.0, kTwoPi);
    l.directional = 0.2;
    return l;
}

double Lighting::factor(double x, double y) const {
    if (spatial_amp == 0.0) return 1.0;
    return 1.0 + spatial_amp * wave(kx * x + phase_x) * wave(ky * y + phase_y);
}

int World::add_texture(const Texture& t) {
    textures.push_back(t);
    return static_cast<int>(textures.size()) - 1;
}

void World::add_wall(Vec2 a, Vec2 b, const std::vector<int>& panel_textures, double panel,
                     double bottom, double top) {
    const double len = norm(b - a);
    const int n = std::max(1, static_cast<int>(std::lround(len / panel)));
    for (int i = 0; i < n; ++i) {
        Segment s;
        s.a = a + (static_cast<double>(i) / n) * (b - a);
        s.b = a + (static_cast<double>(i + 1) / n) * (b - a);
        s.bottom = bottom;
        s.top = top;
        s.texture = panel_textures.empty()
                        ? 0
                        : panel_textures[static_cast<std::size_t>(i) % panel_textures.size()];
        s.u0 = 0.0;
        segments.push_back(s);
    }
}

void World::add_box(Vec2 mn, Vec2 mx, const std::vector<int>& face_textures, double bottom,
                    double top) {
    const Vec2 c[4] = {{mn.x, mn.y}, {mx.x, mn.y}, {mx.x, mx.y}, {mn.x, mx.y}};
    for (int i = 0; i < 4; ++i) {
        Segment s;
        s.a = c[i];
        s.b = c[(i + 1) % 4];
        s.bottom = bottom;
        s.top = top;
        s.texture = face_textures.empty()
                        ? 0
                        : face_textures[static_cast<std::size_t>(i) % face_textures.size()];
        segments.push_back(s);
    }
}

double World::cast(Vec2 p, Vec2 dir, double height) const {
    double best = -1.0;
    for (const Segment& s : segments) {
        if (height < s.bottom || height > s.top) continue;
        const Vec2 e = s.b - s.a;
        const double den = cross(dir, e);
        if (std::fabs(den) < 1e-12) continue;
        const Vec2 w = s.a - p;
        const double t = cross(w, e) / den;
        const double u = cross(w, dir) / den;
        if (t > 1e-9 && u >= 0.0 && u <= 1.0 && (best < 0.0 || t < best)) best = t;
    }
    return best;
}

bool World::blocked(Vec2 p, Vec2 q, double height) const {
    const Vec2 d = q - p;
    for (const Segment& s : segments) {
        if (s.bottom > height) continue;
        const Vec2 e = s.b - s.a;
        const double den = cross(d, e);
        if (std::fabs(den) < 1e-15) continue;
        const Vec2 w = s.a - p;
        const double t = cross(w, e) / den;
        const double u = cross(w, d) / den;
        if (t >= 0.0 && t <= 1.0 && u >= 0.0 && u <= 1.0) return true;
    }
    return false;
}

}  // namespace ratslam::sim
