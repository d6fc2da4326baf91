#include "ratslam/pose_graph.hpp"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <vector>

#include "ratslam/angles.hpp"

namespace ratslam {

namespace {

constexpr double kRadPerDeg = 3.14159265358979323846 / 180.0;
// The anchor's pull and every other pose's: the anchor is held; the
// vanishing pull keeps the system solvable when a part of the map has no
// link (it moves such a pose by nothing measurable).
constexpr double kAnchorWeight = 1e12;
constexpr double kFreeWeight = 1e-9;

// Where a link's `to` end stands in its `from` end's frame, less where the
// link puts it, and the facing's disagreement.
struct Residual {
    double ex, ey, eth;
};

Residual residual_of(const Experience& a, const Experience& b, const Link& l) {
    const double c = std::cos(a.th), s = std::sin(a.th);
    const double dx = b.x - a.x, dy = b.y - a.y;
    return {c * dx + s * dy - l.d * std::cos(l.heading), -s * dx + c * dy - l.d * std::sin(l.heading),
            wrap_angle(b.th - a.th - l.facing)};
}

struct Weights {
    double pos, th;  // 1 / sigma²
};

// As relaxation's rates (ExperienceMap::relax_link): by whose the ends are.
Weights weights_of(const Experience& a, const Experience& b, const PoseGraphSigmas& s) {
    const bool own = a.id.robot == b.id.robot;
    const double m = own ? s.own_m : s.peer_m, r = own ? s.own_rad : s.peer_rad;
    return {1.0 / (m * m), 1.0 / (r * r)};
}

double cost_of(const ExperienceMap& em, const PoseGraphSigmas& s) {
    double cost = 0.0;
    for (std::uint32_t i = 0; i < em.link_count(); ++i) {
        const Link& l = em.link(i);
        const Experience& a = em.experience(l.from);
        const Experience& b = em.experience(l.to);
        const Residual r = residual_of(a, b, l);
        const Weights w = weights_of(a, b, s);
        cost += w.pos * (r.ex * r.ex + r.ey * r.ey) + w.th * r.eth * r.eth;
    }
    return cost;
}

// Which entries of a link's Jacobian (below) can be other than 0: the facing
// residual depends on the two facings only, so of a link's 36 entries of
// J^T W J 28 can be other than 0, whatever the poses.
constexpr bool kJacobianEntry[3][6] = {{true, true, true, true, true, false},
                                       {true, true, true, true, true, false},
                                       {false, false, true, false, false, true}};

constexpr bool hessian_entry(int p, int q) {
    for (int k = 0; k < 3; ++k)
        if (kJacobianEntry[k][p] && kJacobianEntry[k][q]) return true;
    return false;
}

// One link's share of the normal equations H dx = -g: J^T W J (each entry
// that can be other than 0 given to `add(row, column, value)`) and J^T W e
// over its two ends' poses (x, y, th of `from`, then of `to`).
template <typename Add>
void add_link_terms(const ExperienceMap& em, const Link& l, const PoseGraphSigmas& sigmas, Add&& add,
                    Eigen::VectorXd& g) {
    const Experience& a = em.experience(l.from);
    const Experience& b = em.experience(l.to);
    const Residual r = residual_of(a, b, l);
    const Weights w = weights_of(a, b, sigmas);
    const double c = std::cos(a.th), s = std::sin(a.th);
    const double dx = b.x - a.x, dy = b.y - a.y;
    // d(ex, ey, eth) / d(ax, ay, ath, bx, by, bth).
    const double J[3][6] = {{-c, -s, -s * dx + c * dy, c, s, 0.0},
                            {s, -c, -c * dx - s * dy, -s, c, 0.0},
                            {0.0, 0.0, -1.0, 0.0, 0.0, 1.0}};
    const double weight[3] = {w.pos, w.pos, w.th};
    const double e[3] = {r.ex, r.ey, r.eth};
    int index[6];
    for (int k = 0; k < 3; ++k) {
        index[k] = static_cast<int>(3 * l.from) + k;
        index[3 + k] = static_cast<int>(3 * l.to) + k;
    }
    for (int p = 0; p < 6; ++p) {
        double gp = 0.0;
        for (int k = 0; k < 3; ++k) gp += J[k][p] * weight[k] * e[k];
        g[index[p]] += gp;
        for (int q = 0; q < 6; ++q) {
            if (!hessian_entry(p, q)) continue;
            double hpq = 0.0;
            for (int k = 0; k < 3; ++k) hpq += J[k][p] * weight[k] * J[k][q];
            add(index[p], index[q], hpq);
        }
    }
}

double diagonal_weight(int k, std::uint32_t anchor) {
    return static_cast<std::uint32_t>(k / 3) == anchor ? kAnchorWeight : kFreeWeight;
}

// The normal equations' pattern, the same at every step (the links do not
// change): assembled once from triplets, which are freed before the
// factorisation needs its memory.
void assemble_first(const ExperienceMap& em, const PoseGraphSigmas& sigmas, std::uint32_t anchor,
                    Eigen::SparseMatrix<double>& H, Eigen::VectorXd& g) {
    const int dim = static_cast<int>(g.size());
    std::vector<Eigen::Triplet<double>> h;
    h.reserve(static_cast<std::size_t>(em.link_count()) * 28 + static_cast<std::size_t>(dim));
    auto add = [&h](int row, int column, double value) { h.emplace_back(row, column, value); };
    g.setZero();
    for (std::uint32_t i = 0; i < em.link_count(); ++i) add_link_terms(em, em.link(i), sigmas, add, g);
    for (int k = 0; k < dim; ++k) h.emplace_back(k, k, diagonal_weight(k, anchor));
    H.setFromTriplets(h.begin(), h.end());
}

// The same equations at the next step's poses, into H's pattern in place.
void assemble_again(const ExperienceMap& em, const PoseGraphSigmas& sigmas, std::uint32_t anchor,
                    Eigen::SparseMatrix<double>& H, Eigen::VectorXd& g) {
    H.coeffs().setZero();
    g.setZero();
    auto add = [&H](int row, int column, double value) { H.coeffRef(row, column) += value; };
    for (std::uint32_t i = 0; i < em.link_count(); ++i) add_link_terms(em, em.link(i), sigmas, add, g);
    for (int k = 0; k < static_cast<int>(g.size()); ++k) H.coeffRef(k, k) += diagonal_weight(k, anchor);
}

}  // namespace

PoseGraphSigmas pose_graph_sigmas(const ExperienceMapParams& p) {
    return {p.exp_solve_sigma_m, p.exp_solve_sigma_deg * kRadPerDeg, p.exp_solve_peer_sigma_m,
            p.exp_solve_peer_sigma_deg * kRadPerDeg};
}

PoseGraphResult solve_pose_graph(ExperienceMap& em, const PoseGraphSigmas& sigmas, int max_iterations,
                                 std::uint32_t anchor) {
    PoseGraphResult out;
    const std::uint32_t n = em.size();
    if (n == 0 || anchor >= n || em.link_count() == 0) return out;
    out.cost_before = cost_of(em, sigmas);
    const int dim = static_cast<int>(3 * n);
    Eigen::VectorXd g(dim);
    Eigen::SparseMatrix<double> H(dim, dim);
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
    for (int it = 0; it < max_iterations; ++it) {
        // The fill-reducing ordering depends on the pattern only: once.
        if (it == 0) {
            assemble_first(em, sigmas, anchor, H, g);
            solver.analyzePattern(H);
        } else {
            assemble_again(em, sigmas, anchor, H, g);
        }
        solver.factorize(H);
        if (solver.info() != Eigen::Success) break;
        const Eigen::VectorXd step = solver.solve(-g);
        if (solver.info() != Eigen::Success || !step.allFinite()) break;
        double largest = 0.0;
        for (std::uint32_t i = 0; i < n; ++i) {
            Experience& x = em.experience(i);
            x.x += step[3 * i];
            x.y += step[3 * i + 1];
            x.th = wrap_angle(x.th + step[3 * i + 2]);
            for (int k = 0; k < 3; ++k) largest = std::max(largest, std::abs(step[3 * i + k]));
        }
        out.iterations = it + 1;
        out.solved = true;
        if (largest < kPoseGraphStepTolerance) break;
    }
    out.cost_after = out.solved ? cost_of(em, sigmas) : out.cost_before;
    if (out.solved) em.mark_solved();
    return out;
}

PoseGraphResult solve_at_rest(ExperienceMap& em, const ExperienceMapParams& p) {
    if (p.exp_solve_at_rest == 0 || em.solved()) return {};
    return solve_pose_graph(em, pose_graph_sigmas(p));
}

}  // namespace ratslam
