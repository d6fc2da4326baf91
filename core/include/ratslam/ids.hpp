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

}  // namespace ratslam
