#include "ratslam_sim/camera.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "ratslam_sim/rng.hpp"

namespace ratslam::sim {

namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kTwoPi = 6.283185307179586;

struct Hit {
    double t;    // horizontal distance along the ray
    double s;    // position along the segment, 0..1
    int segment;
    double light;  // lighting factor at the hit (gain * spatial * orientation), < 0 = not yet
};

double focal_x(const CameraModel& cam) {
    return 0.5 * cam.width / std::tan(0.5 * cam.hfov);
}

double focal_v(const CameraModel& cam) {
    return cam.panoramic ? 0.5 * cam.height / std::tan(0.5 * cam.vfov) : focal_x(cam);
}

}  // namespace

CameraModel CameraModel::forward(int w, int h, double hfov_rad) {
    CameraModel c;
    c.width = w;
    c.height = h;
    c.panoramic = false;
    c.hfov = hfov_rad;
    return c;
}

CameraModel CameraModel::panorama(int w, int h, double vfov_rad) {
    CameraModel c;
    c.width = w;
    c.height = h;
    c.panoramic = true;
    c.vfov = vfov_rad;
    return c;
}

double CameraModel::column_bearing(double c) const {
    if (panoramic) return kTwoPi * (0.5 - c / width);
    return std::atan((0.5 * width - c) / focal_x(*this));
}

double CameraModel::bearing_column(double bearing) const {
    double b = std::remainder(bearing, kTwoPi);
    if (panoramic) return width * (0.5 - b / kTwoPi);
    if (std::fabs(b) >= 0.5 * kPi) return b > 0 ? -std::numeric_limits<double>::infinity()
                                                 : std::numeric_limits<double>::infinity();
    return 0.5 * width - focal_x(*this) * std::tan(b);
}

double CameraModel::row_of(double c, double dist, double h) const {
    const double k = panoramic ? 1.0 : std::cos(column_bearing(c));
    const double tv = (h - mount_height) / (dist * k);
    return 0.5 * height - tv * focal_v(*this);
}

Image render(const World& world, const CameraModel& cam, const Lighting& light, double x,
             double y, double th, std::uint64_t noise_seed) {
    const int W = cam.width;
    const int H = cam.height;
    const int ss = std::max(1, cam.supersample);
    const double fv = focal_v(cam);
    const double cam_h = cam.mount_height;
    const double ceil_up = world.ceiling_height - cam_h;
    const Vec2 p{x, y};

    // Per-segment constants: length and orientation shading.
    const std::size_t nseg = world.segments.size();
    std::vector<double> seg_len(nseg);
    std::vector<double> seg_shade(nseg);
    const Vec2 ldir{std::cos(light.light_dir), std::sin(light.light_dir)};
    for (std::size_t i = 0; i < nseg; ++i) {
        const Segment& s = world.segments[i];
        const Vec2 e = s.b - s.a;
        seg_len[i] = norm(e);
        const Vec2 n = seg_len[i] > 0 ? (1.0 / seg_len[i]) * Vec2{e.y, -e.x} : Vec2{1, 0};
        seg_shade[i] = (1.0 - light.directional) + light.directional * std::fabs(dot(n, ldir));
    }

    const int rows = H * ss;
    std::vector<double> tan_v(static_cast<std::size_t>(rows));
    for (int j = 0; j < rows; ++j) tan_v[static_cast<std::size_t>(j)] = (0.5 * H - (j + 0.5) / ss) / fv;

    std::vector<double> acc(static_cast<std::size_t>(W) * static_cast<std::size_t>(H), 0.0);
    std::vector<Hit> hits;
    hits.reserve(16);
    const Texture* floor_tex = world.floor_texture >= 0 ? &world.textures[static_cast<std::size_t>(world.floor_texture)] : nullptr;
    const Texture* ceil_tex = world.ceiling_texture >= 0 ? &world.textures[static_cast<std::size_t>(world.ceiling_texture)] : nullptr;

    for (int i = 0; i < W * ss; ++i) {
        const double cx = (i + 0.5) / ss;
        const double bearing = cam.column_bearing(cx);
        const double k = cam.panoramic ? 1.0 : std::cos(bearing);
        const double ang = th + bearing;
        const Vec2 d{std::cos(ang), std::sin(ang)};

        hits.clear();
        for (std::size_t si = 0; si < nseg; ++si) {
            const Segment& s = world.segments[si];
            const Vec2 e = s.b - s.a;
            const double den = cross(d, e);
            if (std::fabs(den) < 1e-12) continue;
            const Vec2 w = s.a - p;
            const double t = cross(w, e) / den;
            const double u = cross(w, d) / den;
            if (t > 1e-6 && u >= 0.0 && u <= 1.0) hits.push_back({t, u, static_cast<int>(si), -1.0});
        }
        std::sort(hits.begin(), hits.end(), [](const Hit& a, const Hit& b) {
            return a.t < b.t || (a.t == b.t && a.segment < b.segment);
        });

        const std::size_t col = static_cast<std::size_t>(i / ss);
        for (int j = 0; j < rows; ++j) {
            const double tv = tan_v[static_cast<std::size_t>(j)];
            double limit = std::numeric_limits<double>::infinity();
            if (tv < 0.0) {
                limit = cam_h / (-tv * k);
            } else if (tv > 0.0 && world.has_ceiling) {
                limit = ceil_up / (tv * k);
            }
            double value = -1.0;
            for (Hit& h : hits) {
                if (h.t > limit) break;
                const double z = cam_h + h.t * k * tv;
                const Segment& s = world.segments[static_cast<std::size_t>(h.segment)];
                if (z >= s.bottom && z <= s.top) {
                    const double u = s.u0 + h.s * seg_len[static_cast<std::size_t>(h.segment)];
                    const double albedo = world.textures[static_cast<std::size_t>(s.texture)].eval(u, z);
                    if (h.light < 0.0)
                        h.light = light.gain * light.factor(x + h.t * d.x, y + h.t * d.y) *
                                  seg_shade[static_cast<std::size_t>(h.segment)];
                    value = h.light * albedo + light.offset;
                    break;
                }
            }
            if (value < 0.0) {
                if (std::isfinite(limit)) {
                    const double gx = x + limit * d.x;
                    const double gy = y + limit * d.y;
                    const Texture* tex = tv < 0.0 ? floor_tex : ceil_tex;
                    const double shade = tv < 0.0 ? world.floor_shade : world.ceiling_shade;
                    const double albedo = tex != nullptr ? tex->eval(gx, gy) : shade;
                    value = light.gain * albedo * light.factor(gx, gy) + light.offset;
                } else {
                    value = light.gain * world.ceiling_shade + light.offset;  // open sky / horizon
                }
            }
            acc[static_cast<std::size_t>(j / ss) * static_cast<std::size_t>(W) + col] += value;
        }
    }

    Image img;
    img.width = W;
    img.height = H;
    img.pixels.resize(acc.size());
    const double inv = 1.0 / (ss * ss);
    Rng rng(noise_seed);
    const bool noisy = cam.pixel_noise > 0.0;
    for (std::size_t n = 0; n < acc.size(); ++n) {
        double v = acc[n] * inv;
        if (noisy) v += cam.pixel_noise * rng.gaussian_fast();
        double q = std::floor(v * 255.0 + 0.5);
        q = q < 0.0 ? 0.0 : (q > 255.0 ? 255.0 : q);
        img.pixels[n] = static_cast<std::uint8_t>(q);
    }
    return img;
}

}  // namespace ratslam::sim
