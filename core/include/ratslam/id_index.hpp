// Finding a template, experience or link by its GlobalId in constant time.
//
// Every delta a peer sends names what it adds and what it links by GlobalId;
// searching the arenas for each would cost a peer's delta time linear in the
// map (80000 links by default), so a robot receiving a whole map would spend
// time quadratic in it. The index is an open-addressing hash table (linear
// probing, at most half full) of arena indices, sized for the arena's
// capacity when the arena is made: it never allocates afterwards. It stores
// only indices; the ids are read from the arena through `id_of`, so the
// index costs 4 bytes per slot (2 to 4 slots per arena entry).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "ratslam/ids.hpp"

namespace ratslam {

class IdIndex {
public:
    // Room for `capacity` entries.
    explicit IdIndex(std::size_t capacity);

    void clear();

    // Records that arena entry `index` holds `id`. At most `capacity` entries;
    // an id already present is found at its first entry.
    void insert(GlobalId id, std::uint32_t index);

    // The arena entry holding `id`, or kNone. `id_of(index)` is that entry's id.
    template <class IdOf>
    std::uint32_t find(GlobalId id, const IdOf& id_of) const {
        for (std::size_t s = home(id);; s = next(s)) {
            const std::uint32_t v = slots_[s];
            if (v == kNone || id_of(v) == id) return v;
        }
    }

    // Forgets arena entry `index`, recorded under `id` (its id before a
    // rename). Backward-shift deletion: the entries after it in its probe run
    // move up, so no tombstones accumulate.
    template <class IdOf>
    void erase(GlobalId id, std::uint32_t index, const IdOf& id_of) {
        std::size_t hole = home(id);
        while (slots_[hole] != index) {
            if (slots_[hole] == kNone) return;  // not recorded
            hole = next(hole);
        }
        for (std::size_t s = next(hole); slots_[s] != kNone; s = next(s)) {
            // An entry may fill the hole unless its home lies cyclically in
            // (hole, s]: then probing from its home would never reach the hole.
            const std::size_t h = home(id_of(slots_[s]));
            const bool home_after_hole = hole <= s ? (hole < h && h <= s) : (hole < h || h <= s);
            if (home_after_hole) continue;
            slots_[hole] = slots_[s];
            hole = s;
        }
        slots_[hole] = kNone;
    }

private:
    std::size_t home(GlobalId id) const;
    std::size_t next(std::size_t s) const { return (s + 1) & mask_; }

    std::vector<std::uint32_t> slots_;  // arena indices; kNone = empty
    std::size_t mask_ = 0;
};

}  // namespace ratslam
