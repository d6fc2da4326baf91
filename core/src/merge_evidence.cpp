#include "ratslam/merge_evidence.hpp"

#include <algorithm>
#include <cmath>

namespace ratslam {

bool template_is_ambiguous(const SharedMap& map, std::uint32_t index, double spread) {
    if (spread <= 0.0 || index >= map.templates().size()) return false;
    const ExperienceMap& em = map.experiences();
    const std::uint32_t first = map.templates().info(index).first_experience;
    if (first == kNone) return false;
    const Experience& f = em.experience(first);
    for (std::uint32_t e = em.experience(first).next_same_template; e != kNone; e = em.experience(e).next_same_template) {
        const Experience& x = em.experience(e);
        if (std::hypot(x.x - f.x, x.y - f.y) > spread) return true;
    }
    return false;
}

MergeEvidence::MergeEvidence(const MergeEvidenceParams& params)
    : p_(params), run_(static_cast<std::size_t>(std::max(1, params.min_matches))) {}

bool MergeEvidence::agree(const MergeTransform& a, const MergeTransform& b) const {
    return std::hypot(a.tx - b.tx, a.ty - b.ty) <= p_.max_translation &&
           std::fabs(wrap_angle(a.rot - b.rot)) <= p_.max_rotation;
}

void MergeEvidence::miss(std::uint64_t frame) {
    if (count_ > 0 && frame - run_[count_ - 1].frame > static_cast<std::uint64_t>(p_.max_gap_frames)) count_ = 0;
}

bool MergeEvidence::add(const MergeCandidate& c) {
    miss(c.frame);
    if (count_ > 0) {
        if (!agree(run_[0].transform, c.transform)) {
            // A match that contradicts the run: the run was (or this is) an
            // aliased match. Start again from this one.
            ++inconsistent_;
            count_ = 0;
        } else {
            // The same peer view again is no new evidence: keep the newest.
            for (std::size_t i = 0; i < count_; ++i)
                if (run_[i].peer_template == c.peer_template) {
                    run_[i] = c;
                    std::rotate(run_.begin() + static_cast<long>(i), run_.begin() + static_cast<long>(i) + 1,
                                run_.begin() + static_cast<long>(count_));
                    return ready();
                }
        }
    }
    if (count_ == run_.size()) {
        std::rotate(run_.begin(), run_.begin() + 1, run_.end());
        --count_;
    }
    run_[count_++] = c;
    return ready();
}

}  // namespace ratslam
