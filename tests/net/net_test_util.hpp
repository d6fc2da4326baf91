// Helpers shared by the net tests: deterministic sample deltas.
#pragma once

#include <cstdint>
#include <vector>

#include "ratslam/delta.hpp"

namespace nettest {

// A blocky, slightly noisy 8-bit view (compresses, but not to nothing).
inline std::vector<std::uint8_t> make_pixels(std::uint32_t cells, std::uint32_t seed) {
    std::vector<std::uint8_t> px(cells);
    std::uint32_t s = seed * 2654435761u + 12345u;
    for (std::uint32_t i = 0; i < cells; ++i) {
        s = s * 1664525u + 1013904223u;
        // 16 grey levels in blocks of 6 pixels, plus one bit of noise.
        px[i] = static_cast<std::uint8_t>(((i / 6 + seed) * 7 % 16) * 12 + ((s >> 24) & 1));
    }
    return px;
}

inline ratslam::Delta make_template(std::uint16_t robot, std::uint32_t seq, const std::vector<std::uint8_t>& px) {
    ratslam::Delta d;
    d.kind = ratslam::DeltaKind::Template;
    d.templ.id = {robot, seq};
    d.templ.mean = 0.25f + static_cast<float>(seq);
    d.templ.pc_x = 1.5f;
    d.templ.pc_y = 2.5f;
    d.templ.pc_th = 3.25f;
    d.templ.compass = -1.25f;
    d.templ.pixels = px.data();
    d.templ.cells = static_cast<std::uint32_t>(px.size());
    return d;
}

inline ratslam::Delta make_experience(std::uint16_t robot, std::uint32_t seq) {
    ratslam::Delta d;
    d.kind = ratslam::DeltaKind::Experience;
    d.experience.id = {robot, seq};
    d.experience.template_id = {robot, seq};
    d.experience.x = 0.1 * seq;
    d.experience.y = -0.2 * seq + robot;
    d.experience.th = 0.01 * seq;
    d.experience.pc = {1.0f, 2.0f, 3.0f};
    d.experience.t_created = 0.1 * seq;
    return d;
}

inline ratslam::Delta make_link(std::uint16_t robot, std::uint32_t seq) {
    ratslam::Delta d;
    d.kind = ratslam::DeltaKind::Link;
    d.link.id = {robot, seq};
    d.link.from = {robot, seq};
    d.link.to = {robot, seq + 1};
    d.link.d = 0.05 + seq;
    d.link.heading = 0.1;
    d.link.facing = -0.1;
    d.link.dt = 0.1;
    return d;
}

inline ratslam::Delta make_merge(std::uint16_t robot, std::uint32_t seq, std::uint16_t merged) {
    ratslam::Delta d;
    d.kind = ratslam::DeltaKind::Merge;
    d.merge.id = {robot, seq};
    d.merge.merged = merged;
    d.merge.transform.dx = 3;
    d.merge.transform.dy = 4;
    d.merge.transform.dth = 5;
    d.merge.transform.rot = 0.5;
    d.merge.transform.tx = 1.25;
    d.merge.transform.ty = -2.5;
    d.merge.transform.dim_xy = 30;
    d.merge.transform.dim_th = 36;
    d.merge.transform.pivot_x = 7.5f;
    d.merge.transform.pivot_y = 8.5f;
    d.merge.merger_template = {robot, 1};
    d.merge.merged_template = {merged, 2};
    d.merge.merger_experience = {robot, 3};
    d.merge.merged_experience = {merged, 4};
    return d;
}

}  // namespace nettest
