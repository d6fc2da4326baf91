// Global identity of everything a robot creates.
#pragma once

#include <cstdint>

namespace ratslam {

// Templates, experiences and links are identified by the robot that created
// them and that robot's own sequence number, so that several robots'
// structures can be united without renumbering (grow-only sets).
struct GlobalId {
    std::uint16_t robot = 0;
    std::uint32_t seq = 0;

    friend bool operator==(const GlobalId&, const GlobalId&) = default;
};

inline constexpr std::uint32_t kNone = 0xFFFFFFFFu;

// A GlobalId as one 64-bit number (robot in the high half).
inline std::uint64_t id_key(GlobalId id) { return (std::uint64_t{id.robot} << 32) | id.seq; }

// splitmix64's finaliser: every input bit changes about half the output
// bits, so it hashes (IdIndex) and sums into a fair order-independent set
// digest (structure_digest).
inline std::uint64_t mix64(std::uint64_t x) {
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

}  // namespace ratslam
