#include <gtest/gtest.h>

#include <vector>

#include "ratslam/merge_evidence.hpp"

namespace ratslam {
namespace {

MergeCandidate candidate(std::uint64_t frame, std::uint32_t peer_template, double tx, double rot = 0.3) {
    MergeCandidate c;
    c.frame = frame;
    c.peer_template = peer_template;
    c.transform.tx = tx;
    c.transform.ty = -2.0;
    c.transform.rot = rot;
    return c;
}

// A map with template 0 seen at the given x positions (y = 0) and template 1 once.
SharedMap map_with_template_seen_at(const std::vector<double>& xs) {
    Params p;
    p.lv.template_x_size = 4;
    p.lv.template_y_size = 2;
    p.lv.vt_max_templates = 4;
    p.em.exp_max_experiences = 16;
    p.em.exp_max_links = 16;
    SharedMap m(p);
    const std::vector<std::uint8_t> pixels(8, 100);
    m.templates().add(GlobalId{0, 0}, pixels.data(), TemplateStore::Info{});
    m.templates().add(GlobalId{0, 1}, pixels.data(), TemplateStore::Info{});
    std::uint32_t seq = 0;
    for (double x : xs) {
        Experience e;
        e.id = GlobalId{0, seq++};
        e.x = x;
        e.template_index = 0;
        m.add_experience(e);
    }
    Experience once;
    once.id = GlobalId{0, seq};
    once.template_index = 1;
    m.add_experience(once);
    return m;
}

TEST(MergeEvidence, ATemplateSeenAtPlacesFarApartIsAmbiguous) {
    const SharedMap near = map_with_template_seen_at({0.0, 0.5, 1.2});
    const SharedMap far = map_with_template_seen_at({0.0, 0.5, 3.0});
    EXPECT_FALSE(template_is_ambiguous(near, 0, 2.0));
    EXPECT_TRUE(template_is_ambiguous(far, 0, 2.0));
    EXPECT_FALSE(template_is_ambiguous(far, 0, 5.0));
    EXPECT_FALSE(template_is_ambiguous(far, 0, 0.0));  // 0 turns the check off
    EXPECT_FALSE(template_is_ambiguous(far, 1, 2.0));  // seen once
    EXPECT_FALSE(template_is_ambiguous(far, 9, 2.0));  // no such template
}

TEST(MergeEvidence, OneMatchNeverMerges) {
    MergeEvidence e(MergeEvidenceParams{});
    EXPECT_FALSE(e.add(candidate(10, 3, 5.0)));
    EXPECT_FALSE(e.ready());
}

TEST(MergeEvidence, ARunOfConsistentDistinctMatchesMerges) {
    MergeEvidence e(MergeEvidenceParams{});
    for (std::uint32_t k = 0; k < 4; ++k) EXPECT_FALSE(e.add(candidate(10 + k, k, 5.0 + 0.1 * k)));
    EXPECT_TRUE(e.add(candidate(14, 4, 5.3)));
    EXPECT_EQ(e.count(), 5u);
    EXPECT_EQ(e.latest().peer_template, 4u);
}

TEST(MergeEvidence, TheSamePeerViewAgainIsNoNewEvidence) {
    MergeEvidence e(MergeEvidenceParams{});
    for (std::uint64_t f = 0; f < 20; ++f) EXPECT_FALSE(e.add(candidate(f, 7, 5.0)));
    EXPECT_EQ(e.count(), 1u);
}

TEST(MergeEvidence, AnInconsistentMatchRestartsTheRun) {
    // Four consistent matches, then an aliased one 3 m off: no merge, and the
    // run restarts from the aliased match.
    MergeEvidence e(MergeEvidenceParams{});
    for (std::uint32_t k = 0; k < 4; ++k) e.add(candidate(k, k, 5.0));
    EXPECT_FALSE(e.add(candidate(4, 9, 8.0)));
    EXPECT_EQ(e.inconsistent(), 1u);
    EXPECT_EQ(e.count(), 1u);
    // A rotation that disagrees by 30 degrees breaks it too.
    EXPECT_FALSE(e.add(candidate(5, 10, 8.0, 0.3 + 0.52)));
    EXPECT_EQ(e.inconsistent(), 2u);
}

TEST(MergeEvidence, ALongGapEndsTheRun) {
    MergeEvidenceParams p;
    p.max_gap_frames = 10;
    MergeEvidence e(p);
    for (std::uint32_t k = 0; k < 4; ++k) e.add(candidate(k, k, 5.0));
    e.miss(30);
    EXPECT_EQ(e.count(), 0u);
    for (std::uint32_t k = 0; k < 4; ++k) e.add(candidate(40 + k, k, 5.0));
    EXPECT_TRUE(e.add(candidate(52, 4, 5.0)));  // a gap of 9 frames still continues
}

TEST(MergeEvidence, RunLengthIsConfigurable) {
    MergeEvidenceParams p;
    p.min_matches = 2;
    MergeEvidence e(p);
    EXPECT_FALSE(e.add(candidate(0, 0, 1.0)));
    EXPECT_TRUE(e.add(candidate(1, 1, 1.0)));
}

}  // namespace
}  // namespace ratslam
