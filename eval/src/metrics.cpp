// ratslam_eval: alignment, ATE, RPE, dead reckoning, time matching, loop-closure metrics.
// Definitions and references in metrics.hpp.
#include "ratslam_eval/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <unordered_map>

#include "ratslam_eval/io.hpp"

namespace ratslam::eval {

namespace {

struct Moments {
  std::size_t n = 0;
  Point2 mu_a, mu_b;
  double var_a = 0.0;                        // 1/n sum |a'|^2
  double sxx = 0, sxy = 0, syx = 0, syy = 0; // S = 1/n sum b' a'^T
};

Moments moments(const std::vector<Point2>& a, const std::vector<Point2>& b) {
  if (a.size() != b.size()) {
    throw std::invalid_argument("alignment: point lists differ in length");
  }
  Moments m;
  m.n = a.size();
  if (m.n == 0) return m;
  const double inv = 1.0 / static_cast<double>(m.n);
  for (std::size_t i = 0; i < m.n; ++i) {
    m.mu_a.x += a[i].x;
    m.mu_a.y += a[i].y;
    m.mu_b.x += b[i].x;
    m.mu_b.y += b[i].y;
  }
  m.mu_a.x *= inv;
  m.mu_a.y *= inv;
  m.mu_b.x *= inv;
  m.mu_b.y *= inv;
  for (std::size_t i = 0; i < m.n; ++i) {
    const double ax = a[i].x - m.mu_a.x, ay = a[i].y - m.mu_a.y;
    const double bx = b[i].x - m.mu_b.x, by = b[i].y - m.mu_b.y;
    m.var_a += ax * ax + ay * ay;
    m.sxx += bx * ax;
    m.sxy += bx * ay;
    m.syx += by * ax;
    m.syy += by * ay;
  }
  m.var_a *= inv;
  m.sxx *= inv;
  m.sxy *= inv;
  m.syx *= inv;
  m.syy *= inv;
  return m;
}

Transform2 align(const std::vector<Point2>& a, const std::vector<Point2>& b, bool with_scale) {
  const Moments m = moments(a, b);
  Transform2 T;
  if (m.n == 0) return T;
  // Umeyama (1991) eqs. (40)-(42) in 2-D: maximise tr(R^T S) over rotations R(theta):
  // tr(R^T S) = cos(theta) (Sxx + Syy) + sin(theta) (Syx - Sxy).
  const double c = m.sxx + m.syy;
  const double s = m.syx - m.sxy;
  const double trace_ds = std::hypot(c, s);
  const bool degenerate = !(m.var_a > 1e-300) || !(trace_ds > 0.0);
  T.theta = degenerate ? 0.0 : std::atan2(s, c);
  T.scale = (with_scale && !degenerate) ? trace_ds / m.var_a : 1.0;
  const double ct = std::cos(T.theta), st = std::sin(T.theta);
  T.tx = m.mu_b.x - T.scale * (ct * m.mu_a.x - st * m.mu_a.y);
  T.ty = m.mu_b.y - T.scale * (st * m.mu_a.x + ct * m.mu_a.y);
  return T;
}

/// SE(2) pose as (x, y, th); a^-1 * b.
Pose2 relative(const Pose2& a, const Pose2& b) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double c = std::cos(a.th), s = std::sin(a.th);
  return Pose2{b.t - a.t, c * dx + s * dy, -s * dx + c * dy, wrap_angle(b.th - a.th)};
}

}  // namespace

Point2 Transform2::apply(Point2 p) const {
  const double c = std::cos(theta), s = std::sin(theta);
  return Point2{scale * (c * p.x - s * p.y) + tx, scale * (s * p.x + c * p.y) + ty};
}

Pose2 Transform2::apply(const Pose2& p) const {
  const Point2 q = apply(Point2{p.x, p.y});
  return Pose2{p.t, q.x, q.y, wrap_angle(p.th + theta)};
}

Transform2 Transform2::inverse() const {
  // x = R^T (y - t) / s
  Transform2 inv;
  inv.theta = -theta;
  inv.scale = 1.0 / scale;
  const double c = std::cos(theta), s = std::sin(theta);
  inv.tx = -(c * tx + s * ty) / scale;
  inv.ty = -(-s * tx + c * ty) / scale;
  return inv;
}

Transform2 align_se2(const std::vector<Point2>& from, const std::vector<Point2>& to) {
  return align(from, to, false);
}

Transform2 align_sim2(const std::vector<Point2>& from, const std::vector<Point2>& to) {
  return align(from, to, true);
}

std::vector<Point2> positions(const std::vector<Pose2>& poses) {
  std::vector<Point2> out;
  out.reserve(poses.size());
  for (const auto& p : poses) out.push_back(Point2{p.x, p.y});
  return out;
}

ErrorStats error_stats(std::vector<double> errors) {
  ErrorStats st;
  st.n = errors.size();
  if (errors.empty()) return st;
  double sum = 0.0, sum2 = 0.0;
  for (double e : errors) {
    sum += e;
    sum2 += e * e;
    st.max = std::max(st.max, e);
  }
  const double n = static_cast<double>(errors.size());
  st.mean = sum / n;
  st.rmse = std::sqrt(sum2 / n);
  std::sort(errors.begin(), errors.end());
  const std::size_t mid = errors.size() / 2;
  st.median = (errors.size() % 2 == 1) ? errors[mid] : 0.5 * (errors[mid - 1] + errors[mid]);
  return st;
}

AteResult ate(const std::vector<Pose2>& est, const std::vector<Pose2>& truth,
              Alignment alignment) {
  if (est.size() != truth.size()) {
    throw std::invalid_argument("ate: trajectories differ in length");
  }
  AteResult r;
  const auto a = positions(est);
  const auto b = positions(truth);
  switch (alignment) {
    case Alignment::None: break;
    case Alignment::SE2: r.transform = align_se2(a, b); break;
    case Alignment::Sim2: r.transform = align_sim2(a, b); break;
  }
  std::vector<double> err;
  err.reserve(a.size());
  double h2 = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Point2 q = r.transform.apply(a[i]);
    err.push_back(std::hypot(q.x - b[i].x, q.y - b[i].y));
    const double dh = wrap_angle(est[i].th + r.transform.theta - truth[i].th);
    h2 += dh * dh;
  }
  r.position = error_stats(std::move(err));
  r.heading_rmse = a.empty() ? 0.0 : std::sqrt(h2 / static_cast<double>(a.size()));
  return r;
}

std::vector<double> default_rpe_lengths() { return {1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0}; }

std::vector<double> travelled(const std::vector<Pose2>& truth) {
  std::vector<double> s(truth.size(), 0.0);
  for (std::size_t i = 1; i < truth.size(); ++i) {
    s[i] = s[i - 1] + std::hypot(truth[i].x - truth[i - 1].x, truth[i].y - truth[i - 1].y);
  }
  return s;
}

RpeResult rpe(const std::vector<Pose2>& est, const std::vector<Pose2>& truth,
              const std::vector<double>& lengths, double scale, std::size_t step) {
  if (est.size() != truth.size()) {
    throw std::invalid_argument("rpe: trajectories differ in length");
  }
  if (step == 0) step = 1;
  const auto dist = travelled(truth);
  RpeResult out;
  double all_t = 0.0, all_r = 0.0;
  for (const double L : lengths) {
    RpeSegmentStats st;
    st.length = L;
    if (!(L > 0.0)) {
      out.per_length.push_back(st);
      continue;
    }
    double sum_t = 0.0, sum_r = 0.0;
    std::size_t j = 0;
    for (std::size_t i = 0; i < truth.size(); i += step) {
      // First j with dist[j] - dist[i] >= L; j only moves forward as i grows.
      j = std::max(j, i);
      while (j < truth.size() && dist[j] - dist[i] < L) ++j;
      if (j >= truth.size()) break;
      const Pose2 q = relative(truth[i], truth[j]);
      Pose2 p = relative(est[i], est[j]);
      p.x *= scale;
      p.y *= scale;
      // E = Q^-1 P
      const Pose2 e = relative(Pose2{0.0, q.x, q.y, q.th}, Pose2{0.0, p.x, p.y, p.th});
      sum_t += std::hypot(e.x, e.y) / L;
      sum_r += std::fabs(e.th) / L;
      ++st.segments;
    }
    if (st.segments > 0) {
      st.trans_per_m = sum_t / static_cast<double>(st.segments);
      st.rot_per_m = sum_r / static_cast<double>(st.segments);
    }
    all_t += sum_t;
    all_r += sum_r;
    out.segments += st.segments;
    out.per_length.push_back(st);
  }
  if (out.segments > 0) {
    out.trans_per_m = all_t / static_cast<double>(out.segments);
    out.rot_per_m = all_r / static_cast<double>(out.segments);
  }
  return out;
}

std::vector<Pose2> dead_reckon(const std::vector<OdometrySample>& odo, const Pose2& start) {
  std::vector<Pose2> out;
  out.reserve(odo.size());
  if (odo.empty()) return out;
  Pose2 p = start;
  p.t = odo[0].t;
  out.push_back(p);
  for (std::size_t i = 1; i < odo.size(); ++i) {
    const double dt = odo[i].t - odo[i - 1].t;
    p.th += odo[i].vrot * dt;
    p.x += odo[i].vtrans * dt * std::cos(p.th);
    p.y += odo[i].vtrans * dt * std::sin(p.th);
    p.t = odo[i].t;
    Pose2 q = p;
    q.th = wrap_angle(q.th);
    out.push_back(q);
  }
  return out;
}

std::optional<std::size_t> nearest_in_time(const std::vector<Pose2>& truth, double t,
                                           double tolerance) {
  if (truth.empty()) return std::nullopt;
  const auto it = std::lower_bound(truth.begin(), truth.end(), t,
                                   [](const Pose2& p, double v) { return p.t < v; });
  std::size_t best = truth.size();
  double best_dt = std::numeric_limits<double>::infinity();
  if (it != truth.end()) {
    best = static_cast<std::size_t>(it - truth.begin());
    best_dt = std::fabs(it->t - t);
  }
  if (it != truth.begin()) {
    const auto prev = std::prev(it);
    const double d = std::fabs(prev->t - t);
    if (d <= best_dt) {
      best = static_cast<std::size_t>(prev - truth.begin());
      best_dt = d;
    }
  }
  if (best < truth.size() && best_dt <= tolerance) return best;
  return std::nullopt;
}

TimeMatch match_by_time(const std::vector<Pose2>& est, const std::vector<Pose2>& truth,
                        double tolerance) {
  TimeMatch m;
  for (std::size_t i = 0; i < est.size(); ++i) {
    if (const auto k = nearest_in_time(truth, est[i].t, tolerance)) {
      m.est_index.push_back(i);
      m.truth_index.push_back(*k);
      m.max_abs_dt = std::max(m.max_abs_dt, std::fabs(truth[*k].t - est[i].t));
    }
  }
  return m;
}

std::vector<bool> revisit_frames(const std::vector<Pose2>& truth, double tolerance,
                                 double min_travel, double min_time) {
  std::vector<bool> out(truth.size(), false);
  if (truth.empty() || !(tolerance > 0.0)) return out;
  const auto dist = travelled(truth);
  // Uniform grid of cell size `tolerance`: a point within `tolerance` of p lies in p's cell
  // or one of its 8 neighbours. Frame j enters the grid once it is eligible for frame i
  // (travel and time since j large enough); eligibility is monotonic in i.
  auto key = [tolerance](double x, double y) {
    const auto cx = static_cast<std::int64_t>(std::floor(x / tolerance));
    const auto cy = static_cast<std::int64_t>(std::floor(y / tolerance));
    return std::pair<std::int64_t, std::int64_t>{cx, cy};
  };
  struct Hash {
    std::size_t operator()(const std::pair<std::int64_t, std::int64_t>& k) const {
      return std::hash<std::int64_t>()(k.first * 73856093LL) ^
             std::hash<std::int64_t>()(k.second * 19349663LL);
    }
  };
  std::unordered_map<std::pair<std::int64_t, std::int64_t>, std::vector<std::size_t>, Hash> grid;
  const double tol2 = tolerance * tolerance;
  std::size_t next = 0;  // next frame to insert
  for (std::size_t i = 0; i < truth.size(); ++i) {
    while (next < i && dist[i] - dist[next] >= min_travel &&
           truth[i].t - truth[next].t >= min_time) {
      grid[key(truth[next].x, truth[next].y)].push_back(next);
      ++next;
    }
    const auto [cx, cy] = key(truth[i].x, truth[i].y);
    bool hit = false;
    for (std::int64_t dx = -1; dx <= 1 && !hit; ++dx) {
      for (std::int64_t dy = -1; dy <= 1 && !hit; ++dy) {
        const auto it = grid.find({cx + dx, cy + dy});
        if (it == grid.end()) continue;
        for (const std::size_t j : it->second) {
          const double ex = truth[j].x - truth[i].x, ey = truth[j].y - truth[i].y;
          if (ex * ex + ey * ey <= tol2) {
            hit = true;
            break;
          }
        }
      }
    }
    out[i] = hit;
  }
  return out;
}

ClosureResult closure_metrics(const std::vector<LoopClosure>& closures,
                              const std::vector<Pose2>& truth, const ClosureParams& params) {
  ClosureResult r;
  const double tol = params.tolerance;
  r.min_travel_used = params.revisit_min_travel >= 0.0 ? params.revisit_min_travel : 5.0 * tol;
  r.window_used = params.recall_window >= 0.0 ? params.recall_window : tol;
  r.claimed = closures.size();
  r.closure_correct.assign(closures.size(), false);
  const auto dist = travelled(truth);

  // Precision. Travel positions of the correct closures, for recall.
  std::vector<double> correct_at;  // ground-truth travelled distance at the closure frame
  for (std::size_t k = 0; k < closures.size(); ++k) {
    const auto a = nearest_in_time(truth, closures[k].t, params.time_tolerance);
    const auto b = nearest_in_time(truth, closures[k].to_t, params.time_tolerance);
    if (!a || !b) {
      ++r.unverifiable;
      continue;
    }
    const double d = std::hypot(truth[*a].x - truth[*b].x, truth[*a].y - truth[*b].y);
    if (d <= tol) {
      r.closure_correct[k] = true;
      ++r.correct;
      correct_at.push_back(dist[*a]);
    }
  }
  if (r.claimed > 0) {
    r.precision = static_cast<double>(r.correct) / static_cast<double>(r.claimed);
  }

  // Recall.
  r.is_revisit = revisit_frames(truth, tol, r.min_travel_used, params.revisit_min_time);
  std::sort(correct_at.begin(), correct_at.end());
  bool in_episode = false, episode_recalled = false;
  auto close_episode = [&]() {
    if (in_episode && episode_recalled) ++r.recalled_episodes;
    in_episode = false;
    episode_recalled = false;
  };
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (!r.is_revisit[i]) {
      close_episode();
      continue;
    }
    if (!in_episode) {
      in_episode = true;
      ++r.revisit_episodes;
    }
    ++r.revisit_frames;
    const auto it = std::lower_bound(correct_at.begin(), correct_at.end(), dist[i] - r.window_used);
    if (it != correct_at.end() && *it <= dist[i] + r.window_used) {
      ++r.recalled_frames;
      episode_recalled = true;
    }
  }
  close_episode();
  if (r.revisit_frames > 0) {
    r.recall = static_cast<double>(r.recalled_frames) / static_cast<double>(r.revisit_frames);
  }
  if (r.revisit_episodes > 0) {
    r.episode_recall =
        static_cast<double>(r.recalled_episodes) / static_cast<double>(r.revisit_episodes);
  }
  return r;
}

}  // namespace ratslam::eval
