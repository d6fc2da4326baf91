// The exchange between robots: what a robot adds to its shared structure,
// as deltas identified by (origin robot, sequence number). The same deltas
// travel between the engines of `ratslam fleet` in one process and, encoded,
// between robots over the network (net/). A delta names what it refers to by
// GlobalId, never by a map index, so it means the same thing in every map.
#pragma once

#include <cstdint>

#include "ratslam/ids.hpp"
#include "ratslam/merge.hpp"
#include "ratslam/pose_cells.hpp"

namespace ratslam {

enum class DeltaKind : std::uint8_t { Template = 1, Experience = 2, Link = 3, Merge = 4 };

// A template (V) and its pose-cell link (B), in the origin's pose-cell frame.
// `pixels` points at `cells` bytes owned by whoever made the delta (the
// origin's map, or a decoder's buffer); it is valid until that owner changes.
struct TemplateDelta {
    GlobalId id;
    float mean = 0.0f;
    float pc_x = 0.0f, pc_y = 0.0f, pc_th = 0.0f;
    const std::uint8_t* pixels = nullptr;
    std::uint32_t cells = 0;
};

// An experience, in the origin's map and pose-cell frames at its creation.
struct ExperienceDelta {
    GlobalId id;
    GlobalId template_id;
    double x = 0.0, y = 0.0, th = 0.0;
    CellPose pc;
    double t_created = 0.0;
};

// A link; its geometry is relative to `from`, so it needs no transform.
struct LinkDelta {
    GlobalId id;
    GlobalId from, to;
    double d = 0.0, heading = 0.0, facing = 0.0, dt = 0.0;
};

// Robot `id.robot` merged robot `merged`'s structure into its own frame with
// `transform` (merged frame -> merger frame), at the matched views and
// experiences named here. Lets the merged robot, and robots that merged
// either of them, place the other without evidence of their own.
struct MergeDelta {
    GlobalId id;  // (merger, merge sequence number)
    std::uint16_t merged = 0;
    MergeTransform transform;
    GlobalId merger_template, merged_template;
    GlobalId merger_experience, merged_experience;
};

struct Delta {
    DeltaKind kind = DeltaKind::Template;
    TemplateDelta templ;
    ExperienceDelta experience;
    LinkDelta link;
    MergeDelta merge;

    GlobalId id() const {
        switch (kind) {
            case DeltaKind::Template: return templ.id;
            case DeltaKind::Experience: return experience.id;
            case DeltaKind::Link: return link.id;
            case DeltaKind::Merge: return merge.id;
        }
        return GlobalId{};
    }
};

}  // namespace ratslam
