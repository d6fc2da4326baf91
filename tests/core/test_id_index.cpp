#include <gtest/gtest.h>

#include <cstdint>
#include <map>
#include <random>
#include <vector>

#include "ratslam/experience_map.hpp"
#include "ratslam/id_index.hpp"
#include "ratslam/local_view.hpp"

namespace ratslam {
namespace {

// An arena of ids, as TemplateStore and ExperienceMap keep them.
struct Arena {
    std::vector<GlobalId> ids;
    IdIndex index;
    explicit Arena(std::size_t capacity) : index(capacity) {}
    std::uint32_t add(GlobalId id) {
        ids.push_back(id);
        index.insert(id, static_cast<std::uint32_t>(ids.size() - 1));
        return static_cast<std::uint32_t>(ids.size() - 1);
    }
    std::uint32_t find(GlobalId id) const {
        return index.find(id, [this](std::uint32_t i) { return ids[i]; });
    }
    void rename(std::uint32_t i, GlobalId id) {
        index.erase(ids[i], i, [this](std::uint32_t j) { return ids[j]; });
        ids[i] = id;
        index.insert(id, i);
    }
};

TEST(IdIndex, FindsEveryIdOfAFullArenaAndNothingElse) {
    constexpr std::uint32_t kCapacity = 5000;
    Arena a(kCapacity);
    // Several robots' sequences, as a fleet's map holds them.
    for (std::uint32_t i = 0; i < kCapacity; ++i) a.add(GlobalId{static_cast<std::uint16_t>(i % 7), i / 7});
    for (std::uint32_t i = 0; i < kCapacity; ++i)
        ASSERT_EQ(a.find(GlobalId{static_cast<std::uint16_t>(i % 7), i / 7}), i) << i;
    EXPECT_EQ(a.find(GlobalId{7, 0}), kNone);
    EXPECT_EQ(a.find(GlobalId{0, kCapacity}), kNone);
    EXPECT_EQ(a.find(GlobalId{0xFFFF, 0}), kNone);
    a.index.clear();
    EXPECT_EQ(a.find(GlobalId{0, 0}), kNone);
}

TEST(IdIndex, AnIdAddedTwiceIsFoundAtItsFirstEntry) {
    Arena a(4);
    a.add(GlobalId{1, 1});
    a.add(GlobalId{1, 2});
    a.add(GlobalId{1, 1});
    EXPECT_EQ(a.find(GlobalId{1, 1}), 0u);
}

TEST(IdIndex, RenamesKeepEveryOtherEntryFindable) {
    // Random renames against a reference map: backward-shift deletion must
    // never strand an entry behind a hole in its probe run.
    constexpr std::uint32_t kCapacity = 3000;
    Arena a(kCapacity);
    std::map<std::uint64_t, std::uint32_t> truth;
    for (std::uint32_t i = 0; i < kCapacity; ++i) {
        a.add(GlobalId{0xFFFF, i});
        truth[id_key(GlobalId{0xFFFF, i})] = i;
    }
    std::mt19937 rng(7);
    for (std::uint32_t step = 0; step < 20000; ++step) {
        const std::uint32_t i = static_cast<std::uint32_t>(rng() % kCapacity);
        const GlobalId fresh{static_cast<std::uint16_t>(1 + rng() % 3), 100000 + step};
        truth.erase(id_key(a.ids[i]));
        a.rename(i, fresh);
        truth[id_key(fresh)] = i;
    }
    for (const auto& [key, index] : truth)
        ASSERT_EQ(a.find(GlobalId{static_cast<std::uint16_t>(key >> 32), static_cast<std::uint32_t>(key)}), index);
    std::uint32_t old_found = 0;
    for (std::uint32_t i = 0; i < kCapacity; ++i) {
        const GlobalId old{0xFFFF, i};
        if (truth.count(id_key(old)) == 0 && a.find(old) != kNone) ++old_found;
    }
    EXPECT_EQ(old_found, 0u);
}

TEST(IdIndex, TheMapsFindByIdAndALinkRenamedIsFoundUnderItsNewId) {
    ExperienceMapParams p;
    p.exp_max_experiences = 10;
    p.exp_max_links = 10;
    ExperienceMap em(p);
    for (std::uint32_t i = 0; i < 3; ++i) {
        Experience e;
        e.id = GlobalId{2, 10 + i};
        em.add_experience(e);
    }
    em.add_link(GlobalId{0xFFFF, 0}, 0, 1, LinkGeometry{}, 0.0);
    em.add_link(GlobalId{2, 5}, 1, 2, LinkGeometry{1.0, 0.0, 0.0}, 1.0);
    EXPECT_EQ(em.find_experience(GlobalId{2, 11}), 1u);
    EXPECT_EQ(em.find_experience(GlobalId{1, 11}), kNone);
    EXPECT_EQ(em.find_link(GlobalId{2, 5}), 1u);
    em.rename_link(0, GlobalId{2, 6});
    EXPECT_EQ(em.find_link(GlobalId{2, 6}), 0u);
    EXPECT_EQ(em.find_link(GlobalId{0xFFFF, 0}), kNone);
    EXPECT_EQ(em.find_link(GlobalId{2, 5}), 1u);
    em.clear();
    EXPECT_EQ(em.find_experience(GlobalId{2, 11}), kNone);
    EXPECT_EQ(em.find_link(GlobalId{2, 6}), kNone);

    TemplateStore store(4, 2, 1);
    const std::uint8_t pixels[2] = {1, 2};
    store.add(GlobalId{3, 0}, pixels, TemplateStore::Info{});
    store.add(GlobalId{4, 0}, pixels, TemplateStore::Info{});
    EXPECT_EQ(store.find(GlobalId{4, 0}), 1u);
    EXPECT_EQ(store.find(GlobalId{3, 1}), kNone);
    store.clear();
    EXPECT_EQ(store.find(GlobalId{4, 0}), kNone);
}

}  // namespace
}  // namespace ratslam
