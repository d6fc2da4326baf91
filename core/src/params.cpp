#include "ratslam/params.hpp"

#include <cstring>

namespace ratslam {

namespace {
int resolve_max(int v, int full) { return v < 0 ? full : v; }
}  // namespace

ParamError validate(const Params& p, int image_width, int image_height) {
    const LocalViewParams& lv = p.lv;
    if (lv.template_x_size < 1) return {"template_x_size", "must be at least 1"};
    if (lv.template_y_size < 1) return {"template_y_size", "must be at least 1"};
    if (lv.vt_shift_match < 0) return {"vt_shift_match", "must not be negative"};
    if (lv.vt_step_match < 1) return {"vt_step_match", "must be at least 1"};
    if (lv.vt_match_threshold < 0) return {"vt_match_threshold", "must not be negative"};
    if (lv.vt_peer_match_threshold < 0) return {"vt_peer_match_threshold", "must not be negative"};
    if (lv.vt_normalisation < 0) return {"vt_normalisation", "must not be negative"};
    if (lv.vt_patch_normalise < 0) return {"vt_patch_normalise", "must not be negative"};
    if (lv.vt_max_templates < 1) return {"vt_max_templates", "must be at least 1"};
    if (lv.vt_match_threads < 0 || lv.vt_match_threads > kMaxMatchThreads)
        return {"vt_match_threads", "must be between 0 and 64"};
    if (lv.vt_panoramic == 0 && 2 * lv.vt_shift_match >= lv.template_x_size)
        return {"vt_shift_match", "must be less than half of template_x_size (forward camera)"};

    const PoseCellParams& pc = p.pc;
    if (pc.pc_dim_xy < 3) return {"pc_dim_xy", "must be at least 3"};
    if (pc.pc_dim_th < 3) return {"pc_dim_th", "must be at least 3"};
    if (pc.pc_w_e_dim < 1 || pc.pc_w_e_dim > pc.pc_dim_xy || pc.pc_w_e_dim > pc.pc_dim_th)
        return {"pc_w_e_dim", "must be between 1 and the smallest pose cell dimension"};
    if (pc.pc_w_i_dim < 1 || pc.pc_w_i_dim > pc.pc_dim_xy || pc.pc_w_i_dim > pc.pc_dim_th)
        return {"pc_w_i_dim", "must be between 1 and the smallest pose cell dimension"};
    if (!(pc.pc_w_e_var > 0)) return {"pc_w_e_var", "must be positive"};
    if (!(pc.pc_w_i_var > 0)) return {"pc_w_i_var", "must be positive"};
    if (pc.pc_global_inhib < 0) return {"pc_global_inhib", "must not be negative"};
    if (pc.vt_active_decay < 0) return {"vt_active_decay", "must not be negative"};
    if (pc.pc_vt_inject_energy < 0) return {"pc_vt_inject_energy", "must not be negative"};
    if (pc.pc_vt_restore < 0) return {"pc_vt_restore", "must not be negative"};
    if (!(pc.pc_cell_x_size > 0)) return {"pc_cell_x_size", "must be positive"};
    if (pc.exp_delta_pc_threshold < 0) return {"exp_delta_pc_threshold", "must not be negative"};
    if (pc.pc_vt_no_inject_newest < 0) return {"pc_vt_no_inject_newest", "must not be negative"};

    const ExperienceMapParams& em = p.em;
    if (em.exp_correction < 0 || em.exp_correction > 1) return {"exp_correction", "must be between 0 and 1"};
    if (em.exp_peer_correction < 0 || em.exp_peer_correction > 1)
        return {"exp_peer_correction", "must be between 0 and 1"};
    if (em.exp_join_view_turn != 0 && em.exp_join_view_turn != 1) return {"exp_join_view_turn", "must be 0 or 1"};
    if (em.exp_join_along_track != 0 && em.exp_join_along_track != 1)
        return {"exp_join_along_track", "must be 0 or 1"};
    if (em.exp_solve_at_rest != 0 && em.exp_solve_at_rest != 1) return {"exp_solve_at_rest", "must be 0 or 1"};
    if (!(em.exp_solve_sigma_m > 0)) return {"exp_solve_sigma_m", "must be positive"};
    if (!(em.exp_solve_sigma_deg > 0)) return {"exp_solve_sigma_deg", "must be positive"};
    if (!(em.exp_solve_peer_sigma_m > 0)) return {"exp_solve_peer_sigma_m", "must be positive"};
    if (!(em.exp_solve_peer_sigma_deg > 0)) return {"exp_solve_peer_sigma_deg", "must be positive"};
    if (em.exp_loops < 0) return {"exp_loops", "must not be negative"};
    if (em.exp_max_experiences < 1) return {"exp_max_experiences", "must be at least 1"};
    if (em.exp_max_links < 1) return {"exp_max_links", "must be at least 1"};

    const VisualOdometryParams& vo = p.vo;
    if (!(vo.camera_fov_deg > 0)) return {"camera_fov_deg", "must be positive"};
    if (!(vo.camera_hz > 0)) return {"camera_hz", "must be positive"};
    if (vo.vtrans_max < 0) return {"vtrans_max", "must not be negative"};

    if (image_width <= 0 || image_height <= 0) return {};
    const int x1 = resolve_max(lv.image_crop_x_max, image_width), y1 = resolve_max(lv.image_crop_y_max, image_height);
    if (lv.image_crop_x_min < 0 || lv.image_crop_x_min >= image_width)
        return {"image_crop_x_min", "is outside the image"};
    if (lv.image_crop_y_min < 0 || lv.image_crop_y_min >= image_height)
        return {"image_crop_y_min", "is outside the image"};
    if (x1 > image_width || x1 <= lv.image_crop_x_min) return {"image_crop_x_max", "is outside the image or before image_crop_x_min"};
    if (y1 > image_height || y1 <= lv.image_crop_y_min) return {"image_crop_y_max", "is outside the image or before image_crop_y_min"};
    if (x1 - lv.image_crop_x_min < lv.template_x_size) return {"template_x_size", "is wider than the crop window"};
    if (y1 - lv.image_crop_y_min < lv.template_y_size) return {"template_y_size", "is taller than the crop window"};

    const struct {
        const char* key_x0; int x0; const char* key_x1; int x1;
        const char* key_y0; int y0; const char* key_y1; int y1;
    } regions[] = {
        {"vtrans_image_x_min", vo.vtrans_image_x_min, "vtrans_image_x_max", vo.vtrans_image_x_max,
         "vtrans_image_y_min", vo.vtrans_image_y_min, "vtrans_image_y_max", vo.vtrans_image_y_max},
        {"vrot_image_x_min", vo.vrot_image_x_min, "vrot_image_x_max", vo.vrot_image_x_max,
         "vrot_image_y_min", vo.vrot_image_y_min, "vrot_image_y_max", vo.vrot_image_y_max},
    };
    for (const auto& r : regions) {
        const int rx1 = resolve_max(r.x1, image_width), ry1 = resolve_max(r.y1, image_height);
        if (r.x0 < 0 || r.x0 >= image_width) return {r.key_x0, "is outside the image"};
        if (r.y0 < 0 || r.y0 >= image_height) return {r.key_y0, "is outside the image"};
        if (rx1 > image_width || rx1 <= r.x0) return {r.key_x1, "is outside the image or before its minimum"};
        if (ry1 > image_height || ry1 <= r.y0) return {r.key_y1, "is outside the image or before its minimum"};
    }
    return {};
}

std::array<StructureKey, kStructureKeys> structure_keys(const Params& p) {
    return {{
        {"template_x_size", static_cast<double>(p.lv.template_x_size)},
        {"template_y_size", static_cast<double>(p.lv.template_y_size)},
        {"vt_panoramic", static_cast<double>(p.lv.vt_panoramic)},
        {"pc_dim_xy", static_cast<double>(p.pc.pc_dim_xy)},
        {"pc_dim_th", static_cast<double>(p.pc.pc_dim_th)},
        {"pc_cell_x_size", p.pc.pc_cell_x_size},
    }};
}

std::string structure_key_names() {
    std::string names;
    for (const StructureKey& k : structure_keys(Params{})) names += (names.empty() ? "" : ", ") + std::string(k.name);
    return names;
}

StructureDifference structure_difference(const Params& a, const Params& b) {
    const auto ka = structure_keys(a), kb = structure_keys(b);
    for (std::size_t k = 0; k < ka.size(); ++k)
        if (ka[k].value != kb[k].value) return {ka[k].name, ka[k].value, kb[k].value};
    return {};
}

std::uint16_t structure_tag(const Params& p) {
    std::uint32_t h = 2166136261u;
    for (const StructureKey& k : structure_keys(p)) {
        std::uint64_t bits = 0;
        std::memcpy(&bits, &k.value, sizeof bits);
        for (int i = 0; i < 8; ++i) {
            h ^= static_cast<std::uint8_t>(bits >> (8 * i));
            h *= 16777619u;
        }
    }
    return static_cast<std::uint16_t>((h >> 16) ^ (h & 0xFFFFu));
}

}  // namespace ratslam
