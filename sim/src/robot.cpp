#include "ratslam_sim/robot.hpp"

#include <algorithm>
#include <cmath>

#include "ratslam_sim/rng.hpp"

namespace ratslam::sim {

namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kStep = 0.02;  // route sampling step (m)

void push_point(std::vector<Vec2>& pts, Vec2 p) {
    if (pts.empty() || norm(p - pts.back()) > 1e-9) pts.push_back(p);
}

// Appends a straight line from the last point to `to`, sampled every kStep.
void line_to(std::vector<Vec2>& pts, Vec2 to) {
    if (pts.empty()) {
        pts.push_back(to);
        return;
    }
    const Vec2 from = pts.back();
    const double len = norm(to - from);
    const int n = static_cast<int>(std::ceil(len / kStep));
    for (int i = 1; i <= n; ++i) push_point(pts, from + (static_cast<double>(i) / n) * (to - from));
}

Route finish(std::vector<Vec2> pts) {
    Route r;
    r.points = std::move(pts);
    r.s.resize(r.points.size());
    double acc = 0.0;
    for (std::size_t i = 0; i < r.points.size(); ++i) {
        if (i > 0) acc += norm(r.points[i] - r.points[i - 1]);
        r.s[i] = acc;
    }
    return r;
}

Vec2 unit(Vec2 v) {
    const double n = norm(v);
    return n > 0 ? (1.0 / n) * v : Vec2{1.0, 0.0};
}

}  // namespace

double wrap_angle(double a) {
    double r = std::remainder(a, 2.0 * kPi);
    if (r <= -kPi) r += 2.0 * kPi;
    return r;
}

Vec2 Route::at(double at) const {
    if (points.empty()) return {};
    if (at <= 0.0) return points.front();
    if (at >= length()) return points.back();
    const auto it = std::upper_bound(s.begin(), s.end(), at);
    const std::size_t i = static_cast<std::size_t>(it - s.begin());  // s[i-1] <= at < s[i]
    const double seg = s[i] - s[i - 1];
    const double f = seg > 0 ? (at - s[i - 1]) / seg : 0.0;
    return points[i - 1] + f * (points[i] - points[i - 1]);
}

Vec2 Route::tangent(double at_s) const {
    if (points.size() < 2) return {1.0, 0.0};
    const double a = std::max(0.0, at_s - 0.03);
    const double b = std::min(length(), at_s + 0.03);
    return unit(at(b) - at(a));
}

double Route::distance_to(Vec2 p) const {
    if (points.empty()) return 1e300;
    double best = norm(p - points.front());
    for (std::size_t i = 1; i < points.size(); ++i) {
        const Vec2 a = points[i - 1];
        const Vec2 e = points[i] - a;
        const double l2 = dot(e, e);
        double f = l2 > 0 ? dot(p - a, e) / l2 : 0.0;
        f = std::clamp(f, 0.0, 1.0);
        best = std::min(best, norm(p - (a + f * e)));
    }
    return best;
}

Route Route::from_waypoints(const std::vector<Vec2>& wp, double radius) {
    std::vector<Vec2> pts;
    if (wp.empty()) return finish(pts);
    pts.push_back(wp.front());
    for (std::size_t i = 1; i + 1 < wp.size(); ++i) {
        const Vec2 in = wp[i] - wp[i - 1];
        const Vec2 out = wp[i + 1] - wp[i];
        const double l1 = norm(in);
        const double l2 = norm(out);
        if (l1 < 1e-9 || l2 < 1e-9) continue;
        const Vec2 d1 = (1.0 / l1) * in;
        const Vec2 d2 = (1.0 / l2) * out;
        const double phi = std::atan2(cross(d1, d2), dot(d1, d2));
        if (std::fabs(phi) < 1e-6 || radius <= 0.0) {
            line_to(pts, wp[i]);
            continue;
        }
        const double half_tan = std::tan(0.5 * std::fabs(phi));
        double tdist = radius * half_tan;
        const double max_t = 0.5 * std::min(l1, l2);
        if (tdist > max_t) tdist = max_t;
        const double r = tdist / half_tan;
        const Vec2 p1 = wp[i] - tdist * d1;
        line_to(pts, p1);
        const double side = phi > 0 ? 1.0 : -1.0;
        const Vec2 left{-d1.y, d1.x};
        const Vec2 c = p1 + (side * r) * left;
        const double a0 = std::atan2(p1.y - c.y, p1.x - c.x);
        const int n = std::max(1, static_cast<int>(std::ceil(std::fabs(phi) * r / kStep)));
        for (int k = 1; k <= n; ++k) {
            const double a = a0 + phi * (static_cast<double>(k) / n);
            push_point(pts, {c.x + r * std::cos(a), c.y + r * std::sin(a)});
        }
    }
    line_to(pts, wp.back());
    return finish(pts);
}

Route Route::ellipse(Vec2 c, double a, double b, double from, double to) {
    std::vector<Vec2> pts;
    const double span = to - from;
    const int n = std::max(1, static_cast<int>(std::ceil(std::fabs(span) * std::max(a, b) / kStep)));
    for (int k = 0; k <= n; ++k) {
        const double phi = from + span * (static_cast<double>(k) / n);
        push_point(pts, {c.x + a * std::cos(phi), c.y + b * std::sin(phi)});
    }
    return finish(pts);
}

Route Route::then(const Route& next) const {
    std::vector<Vec2> pts = points;
    if (!next.points.empty()) {
        line_to(pts, next.points.front());
        for (const Vec2& q : next.points) push_point(pts, q);
    }
    return finish(pts);
}

std::vector<Sample> drive(const Route& route, const RobotParams& rp, const OdometryNoise& odo,
                          const CompassNoise& cn, std::uint64_t seed) {
    std::vector<Sample> out;
    if (route.points.size() < 2) return out;
    const double dt = 1.0 / rp.frame_rate;
    Rng rng(seed);

    Vec2 pos = route.points.front();
    const Vec2 t0 = route.tangent(0.0);
    double th = std::atan2(t0.y, t0.x);
    double v = 0.0;
    double w = 0.0;
    std::size_t idx = 0;
    const double total = route.length();

    auto record = [&](int frame, double vt, double vr) {
        Sample smp;
        smp.t = frame / rp.frame_rate;
        smp.x = pos.x;
        smp.y = pos.y;
        smp.th = th;
        smp.vtrans_true = vt;
        smp.vrot_true = vr;
        // Always draw the same number of deviates per frame.
        const double n1 = rng.gaussian();
        const double n2 = rng.gaussian();
        const double n3 = rng.gaussian();
        if (frame == 0) {
            smp.vtrans = 0.0;
            smp.vrot = 0.0;
        } else {
            smp.vtrans = vt * (1.0 + odo.vtrans_scale) + odo.vtrans_sigma * n1;
            smp.vrot = vr * (1.0 + odo.vrot_scale) + odo.vrot_bias + odo.vrot_sigma * n2;
        }
        smp.compass = wrap_angle(th + cn.bias + cn.sigma * n3);
        out.push_back(smp);
    };
    record(0, 0.0, 0.0);

    for (int frame = 1; frame < rp.max_frames; ++frame) {
        // Progress along the route: closest point within the next metre (monotone,
        // so self-overlapping routes are followed in order).
        std::size_t best = idx;
        double bestd = norm(route.points[idx] - pos);
        for (std::size_t j = idx + 1; j < route.points.size() && route.s[j] <= route.s[idx] + 1.0; ++j) {
            const double d = norm(route.points[j] - pos);
            if (d < bestd) {
                bestd = d;
                best = j;
            }
        }
        idx = best;
        const double remaining = total - route.s[idx];
        if (remaining < 0.02 && frame > 1) break;

        const Vec2 target = route.at(std::min(route.s[idx] + rp.lookahead, total));
        const Vec2 dd = target - pos;
        const double lx = std::cos(th) * dd.x + std::sin(th) * dd.y;
        const double ly = -std::sin(th) * dd.x + std::cos(th) * dd.y;
        const double l2 = lx * lx + ly * ly;
        const double kappa = l2 > 1e-12 ? 2.0 * ly / l2 : 0.0;

        double v_des = rp.max_speed;
        if (std::fabs(kappa) > 1e-9) v_des = std::min(v_des, rp.max_turn_rate / std::fabs(kappa));
        v_des = std::min(v_des, std::sqrt(2.0 * rp.max_accel * remaining));
        v_des = std::max(v_des, 0.05);
        v = std::clamp(v_des, v - rp.max_accel * dt, v + rp.max_accel * dt);
        double w_des = std::clamp(v * kappa, -rp.max_turn_rate, rp.max_turn_rate);
        w = std::clamp(w_des, w - rp.max_turn_accel * dt, w + rp.max_turn_accel * dt);

        // Exact constant-(v, w) arc over dt.
        if (std::fabs(w) > 1e-9) {
            const double r = v / w;
            pos.x += r * (std::sin(th + w * dt) - std::sin(th));
            pos.y -= r * (std::cos(th + w * dt) - std::cos(th));
        } else {
            pos.x += v * dt * std::cos(th);
            pos.y += v * dt * std::sin(th);
        }
        th += w * dt;
        record(frame, v, w);
    }
    return out;
}

}  // namespace ratslam::sim
