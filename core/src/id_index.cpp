#include "ratslam/id_index.hpp"

namespace ratslam {

namespace {
// Slots for `capacity` entries: a power of two at least twice as many, so the
// table is at most half full and every probe run ends at an empty slot.
std::size_t slot_count(std::size_t capacity) {
    std::size_t n = 2;
    while (n < 2 * capacity) n *= 2;
    return n;
}
}  // namespace

IdIndex::IdIndex(std::size_t capacity) : slots_(slot_count(capacity), kNone), mask_(slots_.size() - 1) {}

void IdIndex::clear() {
    for (std::uint32_t& s : slots_) s = kNone;
}

void IdIndex::insert(GlobalId id, std::uint32_t index) {
    std::size_t s = home(id);
    while (slots_[s] != kNone) s = next(s);
    slots_[s] = index;
}

std::size_t IdIndex::home(GlobalId id) const { return static_cast<std::size_t>(mix64(id_key(id))) & mask_; }

}  // namespace ratslam
