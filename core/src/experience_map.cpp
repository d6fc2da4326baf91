#include "ratslam/experience_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "ratslam/angles.hpp"

namespace ratslam {

namespace {
}  // namespace

double wrap_angle(double a) {
    if (a > -kPi && a <= kPi) return a;
    a = std::fmod(a, 2.0 * kPi);
    if (a <= -kPi) a += 2.0 * kPi;
    if (a > kPi) a -= 2.0 * kPi;
    return a;
}

ExperienceMap::ExperienceMap(const ExperienceMapParams& params)
    : p_(params),
      experiences_(params.exp_max_experiences),
      links_(params.exp_max_links),
      dist_(params.exp_max_experiences),
      prev_(params.exp_max_experiences),
      heap_(params.exp_max_experiences),
      heap_pos_(params.exp_max_experiences),
      experience_index_(params.exp_max_experiences),
      link_index_(params.exp_max_links) {}

void ExperienceMap::clear() {
    count_ = 0;
    link_count_ = 0;
    experience_index_.clear();
    link_index_.clear();
    relax_cursor_ = 0;
    unsettle();
}

void ExperienceMap::unsettle() {
    solved_ = false;
    pass_residual_ = 0.0;
    last_pass_residual_ = -1.0;
    stable_passes_ = 0;
}

void ExperienceMap::end_pass(double residual) {
    // A pass's residual stops changing as the positions reach the fixed point
    // of the sweep (it does not reach 0 while loops disagree). The absolute
    // floor settles a map whose links all agree.
    constexpr double kRelative = 1e-6, kFloor = 1e-12;
    const bool stable = last_pass_residual_ >= 0.0 &&
                        std::abs(residual - last_pass_residual_) <= kRelative * residual + kFloor;
    stable_passes_ = stable ? stable_passes_ + 1 : 0;
    last_pass_residual_ = residual;
}

std::uint32_t ExperienceMap::add_experience(const Experience& e) {
    if (count_ == experiences_.size()) return kNone;
    unsettle();
    experiences_[count_] = e;
    experiences_[count_].first_out = kNone;
    experiences_[count_].first_in = kNone;
    experiences_[count_].next_same_template = kNone;
    experience_index_.insert(e.id, static_cast<std::uint32_t>(count_));
    return static_cast<std::uint32_t>(count_++);
}

LinkGeometry ExperienceMap::geometry(double from_x, double from_y, double from_th, double to_x, double to_y,
                                     double to_th) {
    LinkGeometry g;
    const double dx = to_x - from_x, dy = to_y - from_y;
    g.d = std::sqrt(dx * dx + dy * dy);
    g.heading = wrap_angle(std::atan2(dy, dx) - from_th);
    g.facing = wrap_angle(to_th - from_th);
    return g;
}

std::uint32_t ExperienceMap::add_link(GlobalId id, std::uint32_t from, std::uint32_t to, LinkGeometry g, double dt) {
    if (link_count_ == links_.size()) return kNone;
    unsettle();
    const std::uint32_t index = static_cast<std::uint32_t>(link_count_++);
    Link& l = links_[index];
    l.id = id;
    l.from = from;
    l.to = to;
    l.d = g.d;
    l.heading = g.heading;
    l.facing = g.facing;
    l.dt = dt;
    l.next_out = experiences_[from].first_out;
    experiences_[from].first_out = index;
    l.next_in = experiences_[to].first_in;
    experiences_[to].first_in = index;
    link_index_.insert(id, index);
    return index;
}

std::uint32_t ExperienceMap::find_experience(GlobalId id) const {
    return experience_index_.find(id, [this](std::uint32_t i) { return experiences_[i].id; });
}

std::uint32_t ExperienceMap::find_link(GlobalId id) const {
    return link_index_.find(id, [this](std::uint32_t i) { return links_[i].id; });
}

void ExperienceMap::rename_link(std::uint32_t i, GlobalId id) {
    link_index_.erase(links_[i].id, i, [this](std::uint32_t j) { return links_[j].id; });
    links_[i].id = id;
    link_index_.insert(id, i);
}

bool ExperienceMap::linked(std::uint32_t a, std::uint32_t b) const {
    for (std::uint32_t l = experiences_[a].first_out; l != kNone; l = links_[l].next_out)
        if (links_[l].to == b) return true;
    for (std::uint32_t l = experiences_[a].first_in; l != kNone; l = links_[l].next_in)
        if (links_[l].from == b) return true;
    return false;
}

template <bool kMeasure>
double ExperienceMap::relax_link(std::size_t i, std::uint32_t share) {
    const Link& l = links_[i];
    Experience& a = experiences_[l.from];
    Experience& b = experiences_[l.to];
    double k = a.id.robot == b.id.robot ? p_.exp_correction : p_.exp_peer_correction;
    if (share != 1) k /= share;
    // Where the link says `b` should be, seen from `a`.
    const double lx = a.x + l.d * std::cos(a.th + l.heading);
    const double ly = a.y + l.d * std::sin(a.th + l.heading);
    const double ex = (b.x - lx) * k, ey = (b.y - ly) * k;
    a.x += ex;
    a.y += ey;
    b.x -= ex;
    b.y -= ey;
    const double eth = wrap_angle(b.th - (a.th + l.facing)) * k;
    a.th = wrap_angle(a.th + eth);
    b.th = wrap_angle(b.th - eth);
    // Measured at rest only: summing in the frame's sweep costs it ~15%.
    return kMeasure ? ex * ex + ey * ey + eth * eth : 0.0;
}

std::uint64_t ExperienceMap::relax(int loops) {
    unsettle();  // a frame's relaxation is not measured
    for (int pass = 0; pass < loops; ++pass)
        for (std::size_t i = 0; i < link_count_; ++i) relax_link<false>(i);
    return static_cast<std::uint64_t>(std::max(loops, 0)) * link_count_;
}

namespace {

// Link i's share of its correction under relax_shared: its count of parallel
// links, 1 without an entry or with 0.
std::uint32_t share_of(const std::vector<std::uint32_t>& parallel, std::size_t i) {
    return i < parallel.size() ? std::max<std::uint32_t>(parallel[i], 1) : 1;
}

}  // namespace

std::uint64_t ExperienceMap::relax_shared(int loops, const std::vector<std::uint32_t>& parallel) {
    unsettle();
    for (int pass = 0; pass < loops; ++pass)
        for (std::size_t i = 0; i < link_count_; ++i)
            relax_link<false>(i, share_of(parallel, i));
    return static_cast<std::uint64_t>(std::max(loops, 0)) * link_count_;
}

int ExperienceMap::relax_shared_until_settled(int min_loops, int max_loops,
                                              const std::vector<std::uint32_t>& parallel) {
    unsettle();
    int passes = 0;
    for (; passes < max_loops && (passes < min_loops || !settled()); ++passes) {
        double residual = 0.0;
        for (std::size_t i = 0; i < link_count_; ++i)
            residual += relax_link<true>(i, share_of(parallel, i));
        end_pass(residual);
    }
    return passes;
}

std::uint64_t ExperienceMap::relax_bounded(int loops) {
    if (solved_) return 0;
    const std::uint64_t budget = p_.exp_relax_max_updates;
    const std::uint64_t wanted = static_cast<std::uint64_t>(std::max(loops, 0)) * link_count_;
    if (budget == 0 || wanted <= budget) {
        relax_cursor_ = 0;  // the next budgeted sweep starts at link 0 again
        return relax(loops);
    }
    unsettle();
    for (std::uint64_t n = 0; n < budget; ++n) {
        if (relax_cursor_ >= link_count_) relax_cursor_ = 0;
        relax_link<false>(relax_cursor_++);
    }
    return budget;
}

std::uint64_t ExperienceMap::relax_at_rest(std::uint64_t updates) {
    if (link_count_ == 0) {
        stable_passes_ = kSettledPasses;  // nothing to relax: settled at once
        return 0;
    }
    // A frame's bounded sweep may have left the cursor at the end (its
    // unsettle() already dropped the partial pass).
    if (relax_cursor_ >= link_count_) relax_cursor_ = 0;
    if (updates > 0) solved_ = false;
    for (std::uint64_t n = 0; n < updates; ++n) {
        pass_residual_ += relax_link<true>(relax_cursor_++);
        if (relax_cursor_ == link_count_) {  // a whole pass: it counts now
            relax_cursor_ = 0;
            end_pass(pass_residual_);
            pass_residual_ = 0.0;
        }
    }
    return updates;
}

double ExperienceMap::shortest_path(std::uint32_t from, std::uint32_t to, std::vector<std::uint32_t>& path) {
    path.clear();
    const std::uint32_t n = size();
    if (from >= n || to >= n) return -1.0;
    const double inf = std::numeric_limits<double>::infinity();
    constexpr std::uint32_t kNotInHeap = kNone;
    for (std::uint32_t i = 0; i < n; ++i) {
        dist_[i] = inf;
        prev_[i] = kNone;
        heap_pos_[i] = kNotInHeap;
    }
    // Binary min-heap of experience indices keyed by dist_, with positions so
    // keys can decrease in place; fixed arrays, no allocation.
    std::uint32_t heap_size = 0;
    auto swap_nodes = [&](std::uint32_t i, std::uint32_t j) {
        std::swap(heap_[i], heap_[j]);
        heap_pos_[heap_[i]] = i;
        heap_pos_[heap_[j]] = j;
    };
    auto sift_up = [&](std::uint32_t i) {
        while (i > 0) {
            const std::uint32_t parent = (i - 1) / 2;
            if (dist_[heap_[parent]] <= dist_[heap_[i]]) break;
            swap_nodes(i, parent);
            i = parent;
        }
    };
    auto sift_down = [&](std::uint32_t i) {
        for (;;) {
            const std::uint32_t l = 2 * i + 1, r = l + 1;
            std::uint32_t m = i;
            if (l < heap_size && dist_[heap_[l]] < dist_[heap_[m]]) m = l;
            if (r < heap_size && dist_[heap_[r]] < dist_[heap_[m]]) m = r;
            if (m == i) break;
            swap_nodes(i, m);
            i = m;
        }
    };
    auto relax_edge = [&](std::uint32_t u, std::uint32_t v, double w) {
        const double nd = dist_[u] + w;
        if (nd >= dist_[v]) return;
        dist_[v] = nd;
        prev_[v] = u;
        if (heap_pos_[v] == kNotInHeap) {
            heap_[heap_size] = v;
            heap_pos_[v] = heap_size;
            ++heap_size;
        }
        sift_up(heap_pos_[v]);
    };

    dist_[from] = 0.0;
    heap_[0] = from;
    heap_pos_[from] = 0;
    heap_size = 1;
    while (heap_size > 0) {
        const std::uint32_t u = heap_[0];
        if (u == to) break;
        --heap_size;
        if (heap_size > 0) {
            heap_[0] = heap_[heap_size];
            heap_pos_[heap_[0]] = 0;
            sift_down(0);
        }
        heap_pos_[u] = kNotInHeap - 1;  // settled: never re-inserted (weights >= 0)
        for (std::uint32_t l = experiences_[u].first_out; l != kNone; l = links_[l].next_out)
            if (heap_pos_[links_[l].to] != kNotInHeap - 1) relax_edge(u, links_[l].to, std::max(0.0, links_[l].dt));
        for (std::uint32_t l = experiences_[u].first_in; l != kNone; l = links_[l].next_in)
            if (heap_pos_[links_[l].from] != kNotInHeap - 1) relax_edge(u, links_[l].from, std::max(0.0, links_[l].dt));
    }
    if (dist_[to] == inf) return -1.0;
    for (std::uint32_t v = to; v != kNone; v = prev_[v]) path.push_back(v);
    std::reverse(path.begin(), path.end());
    return dist_[to];
}

}  // namespace ratslam
