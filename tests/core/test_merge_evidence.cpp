#include <gtest/gtest.h>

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
