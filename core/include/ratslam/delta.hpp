// The exchange between robots: what a robot adds to its shared structure,
// as deltas identified by (origin robot, sequence number). The same deltas
// travel between the engines of `ratslam fleet` in one process and, encoded,
// between robots over the network (net/). A delta names what it refers to by
// GlobalId, never by a map index, so it means the same thing in every map.
#pragma once

#include <cstdint>
#include <vector>

#include "ratslam/engine.hpp"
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
    float compass = kNoTemplateCompass;  // TemplateStore::Info::compass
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

// Where collect_deltas stopped in each arena: everything before these
// indices has been published.
struct DeltaCursor {
    std::uint32_t templates = 0, experiences = 0, links = 0;
};

// Appends the deltas of what `robot` created in `map` since `cursor`
// (templates, then experiences, then links, so each refers only to what came
// before it) and moves the cursor. Template deltas point into `map`.
// Appends to `out`, which allocates only beyond its reserved capacity.
void collect_deltas(const SharedMap& map, std::uint16_t robot, DeltaCursor& cursor, std::vector<Delta>& out);

enum class ApplyStatus {
    Applied,
    Duplicate,  // already held (the same id, or for a link the same pair of experiences)
    Missing,    // refers to something not held yet: keep it and try again later
    Full,       // an arena is full
    Invalid,    // wrong template size
};

// Applies a template, experience or link delta to `map`, moved into the
// map's frames by `t` (identity_transform for a map in the origin's frames).
// Idempotent: applying a delta again, or in another order, changes nothing
// more. A link to an experience that has no link yet (one just applied from a
// delta) places that experience where the link says, relative to `from`: the
// origin's pose at creation means little once two maps are relaxed apart.
// Lookups by GlobalId take constant time (IdIndex).
ApplyStatus apply_delta(SharedMap& map, const Delta& d, const MergeTransform& t);

// An order-independent digest of a structure: the ids of its experiences, the
// pairs of experiences its links join (a pair once, whichever robot's link
// joined it) and the number of templates. Equal digests mean equal
// structures, whatever order they were built in and whatever frame they are
// in. Template ids are left out: a merge keeps the base's twin of the matched
// view (no template is duplicated), so which twin a robot holds depends on
// who merged whom; the experiences of both twins are the same.
std::uint64_t structure_digest(const SharedMap& map);

}  // namespace ratslam
