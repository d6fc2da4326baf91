#include "plot_map.hpp"

#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>

#include "ratslam/map_file.hpp"
#include "ratslam_eval/cli.hpp"
#include "ratslam_eval/plot.hpp"
#include "ratslam_io/files.hpp"

namespace ratslam::tools {

bool params_for_map_file(const std::string& bytes, Params& params, int& width, int& height, std::string& error) {
    MapInfo info;
    if (!read_map_info(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), info, error)) return false;
    params = Params{};
    params.lv.template_x_size = info.template_x_size;
    params.lv.template_y_size = info.template_y_size;
    params.lv.vt_panoramic = info.vt_panoramic;
    params.pc.pc_dim_xy = info.pc_dim_xy;
    params.pc.pc_dim_th = info.pc_dim_th;
    if (info.pc_cell_x_size > 0.0) params.pc.pc_cell_x_size = info.pc_cell_x_size;  // recorded since version 5
    params.lv.vt_max_templates = std::max<std::uint32_t>(1, info.templates);
    params.em.exp_max_experiences = std::max<std::uint32_t>(1, info.experiences);
    params.em.exp_max_links = std::max<std::uint32_t>(1, info.links);
    width = info.image_width;
    height = info.image_height;
    if (width <= 0 || height <= 0 || info.template_x_size <= 0 || info.template_y_size <= 0 || info.pc_dim_xy < 3 ||
        info.pc_dim_th < 3) {
        error = "corrupted map file: impossible sizes in the header";
        return false;
    }
    return true;
}

bool load_map_file(const std::string& path, MapFileData& file, std::string& error) {
    std::string bytes;
    if (!io::read_file(path, bytes, error)) return false;
    Params params;
    int width = 0, height = 0;
    if (!params_for_map_file(bytes, params, width, height, error)) {
        error = path + ": " + error;
        return false;
    }
    MapInfo info;
    read_map_info(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), info, error);  // checked above
    auto engine = std::make_unique<Engine>(params, info.robot, width, height);
    if (!decode_map(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), engine->robot(), width, height,
                    error)) {
        error = path + ": " + error;
        return false;
    }
    const ExperienceMap& em = engine->map().experiences();
    file = MapFileData{};
    file.robot = info.robot;
    file.templates = engine->map().templates().size();
    eval::MapData& out = file.map;
    for (std::uint32_t i = 0; i < em.size(); ++i) {
        const Experience& e = em.experience(i);
        out.experiences.push_back(eval::Experience{i, e.id.robot, e.id.seq, e.t_created, e.x, e.y, e.th, e.template_index,
                                                   e.pc.x, e.pc.y, e.pc.th});
    }
    out.pc_dim_xy = params.pc.pc_dim_xy;
    out.pc_dim_th = params.pc.pc_dim_th;
    for (std::uint32_t i = 0; i < em.link_count(); ++i) {
        const Link& l = em.link(i);
        out.links.push_back(eval::Link{l.from, l.to, l.d, l.heading, l.facing, l.dt});
    }
    const RelativePose r = engine->robot().relative_pose();
    if (r.experience != kNone) {
        const MapPose m = compose(em.experience(r.experience), r);
        out.trajectory.push_back(eval::Pose2{engine->robot().state().t_prev, m.x, m.y, m.th});
    }
    return true;
}

namespace {

bool read_map_file_for_eval(const std::string& path, eval::MapData& map, std::int64_t& robot, long long& templates,
                            std::string& error) {
    MapFileData file;
    if (!load_map_file(path, file, error)) return false;
    map = std::move(file.map);
    robot = file.robot;
    templates = file.templates;
    return true;
}

}  // namespace

int eval_main(int argc, char** argv) { return eval::eval_main_reading_map_files(argc, argv, read_map_file_for_eval); }
int plot_main(int argc, char** argv) { return eval::plot_main_reading_map_files(argc, argv, read_map_file_for_eval); }

}  // namespace ratslam::tools
