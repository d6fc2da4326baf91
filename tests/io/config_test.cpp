#include "ratslam_io/config.hpp"
#include "ratslam_io/files.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <sstream>
#include <string>

#include "test_util.hpp"

namespace ratslam::io {
namespace {

using ::testing::HasSubstr;
using test::TempDir;
using test::write_text;

const std::string kData = RATSLAM_IO_TEST_DATA;

// Writes `text` as NAME in a temp dir and loads it.
struct Loaded {
    bool ok = false;
    Config config;
    std::string error;
    std::string path;
};

Loaded load_text(const TempDir& dir, const std::string& name, const std::string& text) {
    Loaded r;
    r.path = dir / name;
    write_text(r.path, text);
    r.ok = load_config(r.path, r.config, r.error);
    return r;
}

// Every field must equal the default, except those the caller changed.
void expect_params_equal(const Config& a, const Config& b) {
    for (const ConfigKey& key : config_keys()) {
        EXPECT_EQ(format_value(key, a), format_value(key, b)) << "key " << key.name;
    }
}

TEST(Config, IratausLoadsUnchanged) {
    Params p;
    GeneralConfig g;
    std::string error;
    ASSERT_TRUE(load_config(kData + "/config_irataus.txt", p, g, error)) << error;
    EXPECT_EQ(g.topic_root, "irat_red");
    EXPECT_EQ(p.lv.image_crop_y_max, 150);
    EXPECT_EQ(p.lv.template_x_size, 60);
    EXPECT_EQ(p.lv.template_y_size, 20);
    EXPECT_EQ(p.lv.vt_shift_match, 4);
    EXPECT_EQ(p.lv.vt_step_match, 1);
    EXPECT_DOUBLE_EQ(p.lv.vt_match_threshold, 0.03);
    EXPECT_DOUBLE_EQ(p.pc.vt_active_decay, 1.0);
    EXPECT_EQ(p.pc.pc_dim_xy, 11);
    EXPECT_DOUBLE_EQ(p.pc.pc_vt_inject_energy, 0.1);
    EXPECT_DOUBLE_EQ(p.pc.pc_cell_x_size, 0.015);
    EXPECT_DOUBLE_EQ(p.pc.exp_delta_pc_threshold, 2.0);
    EXPECT_EQ(p.em.exp_loops, 20);
    EXPECT_DOUBLE_EQ(p.em.exp_initial_em_deg, 140.0);
    // Keys not given keep their defaults.
    const Params d;
    EXPECT_EQ(p.lv.image_crop_x_min, d.lv.image_crop_x_min);
    EXPECT_EQ(p.lv.image_crop_x_max, -1);
    EXPECT_EQ(p.lv.image_crop_y_min, 0);
    EXPECT_EQ(p.pc.pc_dim_th, 36);
    EXPECT_DOUBLE_EQ(p.pc.pc_vt_restore, 0.05);
    EXPECT_DOUBLE_EQ(p.em.exp_correction, 0.5);
    EXPECT_EQ(p.lv.vt_max_templates, d.lv.vt_max_templates);
    EXPECT_EQ(p.vo.vtrans_image_x_max, -1);
    EXPECT_DOUBLE_EQ(p.vo.camera_fov_deg, 50.0);
}

TEST(Config, NewCollegeLoadsUnchanged) {
    Params p;
    GeneralConfig g;
    std::string error;
    ASSERT_TRUE(load_config(kData + "/config_newcollege.txt", p, g, error)) << error;
    EXPECT_EQ(g.topic_root, "/newcollege/");
    EXPECT_EQ(p.lv.vt_panoramic, 1);
    EXPECT_EQ(p.lv.vt_patch_normalise, 2);
    EXPECT_EQ(p.lv.template_x_size, 60);
    EXPECT_EQ(p.lv.template_y_size, 10);
    EXPECT_DOUBLE_EQ(p.lv.vt_match_threshold, 0.054);
    EXPECT_DOUBLE_EQ(p.pc.vt_active_decay, 1.0);
    EXPECT_DOUBLE_EQ(p.pc.pc_cell_x_size, 1.0);
    EXPECT_EQ(p.pc.pc_dim_xy, 30);
    EXPECT_DOUBLE_EQ(p.pc.exp_delta_pc_threshold, 2.0);
    EXPECT_DOUBLE_EQ(p.pc.pc_vt_inject_energy, 0.2);
    EXPECT_EQ(p.em.exp_loops, 100);
    EXPECT_EQ(p.lv.vt_shift_match, 25);  // default kept
    EXPECT_DOUBLE_EQ(p.em.exp_initial_em_deg, 90.0);
}

TEST(Config, StLuciaLoadsUnchanged) {
    Params p;
    GeneralConfig g;
    g.topic_root = "previous";
    std::string error;
    ASSERT_TRUE(load_config(kData + "/config_stlucia.txt", p, g, error)) << error;
    EXPECT_EQ(g.topic_root, "");
    EXPECT_EQ(p.lv.image_crop_x_min, 40);
    EXPECT_EQ(p.lv.image_crop_x_max, 600);
    EXPECT_EQ(p.lv.image_crop_y_min, 150);
    EXPECT_EQ(p.lv.image_crop_y_max, 300);
    EXPECT_EQ(p.lv.template_x_size, 60);
    EXPECT_EQ(p.lv.template_y_size, 10);
    EXPECT_EQ(p.lv.vt_shift_match, 5);
    EXPECT_EQ(p.lv.vt_step_match, 1);
    EXPECT_DOUBLE_EQ(p.lv.vt_match_threshold, 0.085);
    EXPECT_DOUBLE_EQ(p.lv.vt_normalisation, 0.4);
    EXPECT_DOUBLE_EQ(p.pc.pc_vt_restore, 0.04);
    EXPECT_DOUBLE_EQ(p.pc.pc_cell_x_size, 2.0);
    EXPECT_EQ(p.pc.pc_dim_xy, 30);
    EXPECT_DOUBLE_EQ(p.pc.exp_delta_pc_threshold, 1.0);
    EXPECT_DOUBLE_EQ(p.pc.pc_vt_inject_energy, 0.15);
    EXPECT_EQ(p.em.exp_loops, 20);
    EXPECT_EQ(p.vo.vtrans_image_x_min, 195);
    EXPECT_EQ(p.vo.vtrans_image_x_max, 475);
    EXPECT_EQ(p.vo.vtrans_image_y_min, 270);
    EXPECT_EQ(p.vo.vtrans_image_y_max, 430);
    EXPECT_EQ(p.vo.vrot_image_x_min, 195);
    EXPECT_EQ(p.vo.vrot_image_x_max, 475);
    EXPECT_EQ(p.vo.vrot_image_y_min, 75);
    EXPECT_EQ(p.vo.vrot_image_y_max, 240);
    EXPECT_DOUBLE_EQ(p.vo.camera_fov_deg, 53.0);
    EXPECT_DOUBLE_EQ(p.vo.camera_hz, 10.0);
    EXPECT_DOUBLE_EQ(p.vo.vtrans_scaling, 1000.0);
    EXPECT_DOUBLE_EQ(p.vo.vtrans_max, 20.0);
    EXPECT_EQ(p.pc.pc_dim_th, 36);  // default kept
}

TEST(Config, EmptyFileKeepsDefaults) {
    TempDir dir;
    for (const char* name : {"empty.ini", "empty.toml"}) {
        const Loaded r = load_text(dir, name, "");
        ASSERT_TRUE(r.ok) << r.error;
        expect_params_equal(r.config, Config{});
    }
}

TEST(Config, KeysAreUniqueAndInKnownSections) {
    std::set<std::string_view> names;
    const std::set<std::string_view> sections = {"general", "ratslam", "visual_odometry", "draw"};
    for (const ConfigKey& key : config_keys()) {
        EXPECT_TRUE(names.insert(key.name).second) << "duplicate " << key.name;
        EXPECT_TRUE(sections.count(key.section)) << key.name;
        EXPECT_FALSE(key.meaning.empty()) << key.name;
        EXPECT_EQ(find_config_key(key.name), &key);
    }
    EXPECT_EQ(find_config_key("no_such_key"), nullptr);
}

// A valid value different from the default, for every settable key.
std::string other_value(const ConfigKey& key, std::size_t i) {
    const Config defaults;
    const std::string def = format_value(key, defaults);
    switch (key.type()) {
        case ValueType::Integer:
        case ValueType::Unsigned32: {
            long long v = std::stoll(def);
            long long c = (v == -1) ? 17 + static_cast<long long>(i) : v + 1;
            if (static_cast<double>(c) > key.max) c = static_cast<long long>(key.min);
            return std::to_string(c);
        }
        case ValueType::Real: {
            const double v = std::stod(def);
            double c = v + 0.25;
            if (c > key.max) c = v * 0.5;
            std::ostringstream os;
            os.precision(17);
            os << c;
            return os.str();
        }
        case ValueType::String:
            return "robot_" + std::to_string(i);
        case ValueType::Ignored:
            return "7";
    }
    return {};
}

TEST(Config, EveryKeyCanBeSetInBothFormats) {
    std::ostringstream ini;
    std::ostringstream toml;
    const std::string order[] = {"general", "ratslam", "visual_odometry", "draw"};
    for (const std::string& section : order) {
        ini << '[' << section << "]\n";
        toml << '[' << section << "]\n";
        std::size_t i = 0;
        for (const ConfigKey& key : config_keys()) {
            ++i;
            if (key.section != section) continue;
            const std::string v = other_value(key, i);
            ini << key.name << " = " << v << '\n';
            const bool quoted = key.type() == ValueType::String;
            toml << key.name << " = " << (quoted ? "\"" + v + "\"" : v) << '\n';
        }
    }
    TempDir dir;
    const Loaded a = load_text(dir, "all.ini", ini.str());
    ASSERT_TRUE(a.ok) << a.error << "\n" << ini.str();
    const Loaded b = load_text(dir, "all.toml", toml.str());
    ASSERT_TRUE(b.ok) << b.error << "\n" << toml.str();
    const Config defaults;
    std::size_t i = 0;
    for (const ConfigKey& key : config_keys()) {
        ++i;
        if (key.type() == ValueType::Ignored) continue;
        EXPECT_NE(format_value(key, a.config), format_value(key, defaults)) << key.name;
        EXPECT_EQ(format_value(key, a.config), format_value(key, b.config)) << key.name;
        if (key.type() == ValueType::Real) {
            EXPECT_DOUBLE_EQ(std::stod(format_value(key, a.config)), std::stod(other_value(key, i)))
                << key.name;
        } else {
            EXPECT_EQ(format_value(key, a.config), other_value(key, i)) << key.name;
        }
    }
}

// `--set KEY=VALUE`: every key the files take, with the same types and ranges.
TEST(Config, EveryKeyCanBeSetOnTheCommandLine) {
    Config c;
    std::size_t i = 0;
    for (const ConfigKey& key : config_keys()) {
        ++i;
        if (key.type() == ValueType::Ignored) continue;
        std::string error;
        ASSERT_TRUE(apply_config_setting(std::string(key.name) + "=" + other_value(key, i), c, error)) << error;
    }
    // As if every key had been given in a file.
    const Config defaults;
    i = 0;
    for (const ConfigKey& key : config_keys()) {
        ++i;
        if (key.type() == ValueType::Ignored) continue;
        EXPECT_NE(format_value(key, c), format_value(key, defaults)) << key.name;
        if (key.type() == ValueType::Real)
            EXPECT_DOUBLE_EQ(std::stod(format_value(key, c)), std::stod(other_value(key, i))) << key.name;
        else
            EXPECT_EQ(format_value(key, c), other_value(key, i)) << key.name;
    }
}

TEST(Config, ASettingChangesItsKeyAloneAndTheLastOneWins) {
    Config c;
    c.params.lv.vt_match_threshold = 0.05;
    std::string error;
    ASSERT_TRUE(apply_config_setting(" exp_settle_frames = 10 ", c, error)) << error;
    ASSERT_TRUE(apply_config_setting("exp_settle_frames=4", c, error)) << error;
    ASSERT_TRUE(apply_config_setting("topic_root=/irat_red", c, error)) << error;
    EXPECT_EQ(c.params.em.exp_settle_frames, 4);
    EXPECT_EQ(c.general.topic_root, "/irat_red");
    Config expected;
    expected.params.lv.vt_match_threshold = 0.05;
    expected.params.em.exp_settle_frames = 4;
    expected.general.topic_root = "/irat_red";
    for (const ConfigKey& key : config_keys())
        EXPECT_EQ(format_value(key, c), format_value(key, expected)) << key.name;
}

TEST(ConfigErrors, ABadSettingIsNamedAndChangesNothing) {
    const std::pair<const char*, const char*> cases[] = {
        {"pc_dim_z=3", "--set 'pc_dim_z=3': unknown key 'pc_dim_z'"},
        {"pc_dim_xy", "--set 'pc_dim_xy': expected KEY=VALUE"},
        {"=3", "--set '=3': expected KEY=VALUE"},
        {"pc_dim_xy=abc", "--set 'pc_dim_xy=abc': key 'pc_dim_xy': expected an integer >= 3, got 'abc'"},
        {"pc_dim_xy=2", "--set 'pc_dim_xy=2': key 'pc_dim_xy': expected an integer >= 3, got '2'"},
        {"pc_cell_x_size=0", "--set 'pc_cell_x_size=0': key 'pc_cell_x_size': expected a number > 0, got '0'"},
        {"enable=1", "--set 'enable=1': key 'enable' is one of OpenRatSLAM's graphics keys, which are ignored"},
    };
    for (const auto& [setting, message] : cases) {
        Config c;
        c.params.pc.pc_dim_xy = 31;
        std::string error;
        EXPECT_FALSE(apply_config_setting(setting, c, error)) << setting;
        EXPECT_EQ(error, message) << setting;
        EXPECT_EQ(c.params.pc.pc_dim_xy, 31) << setting;
    }
}

// Every field of params.hpp, by name: the table must reach each of them.
TEST(Config, TableCoversEveryParamsField) {
    std::ostringstream ini;
    ini << "[ratslam]\n"
           "image_crop_x_min=1\nimage_crop_x_max=2\nimage_crop_y_min=3\nimage_crop_y_max=4\n"
           "template_x_size=5\ntemplate_y_size=6\nvt_shift_match=7\nvt_step_match=8\n"
           "vt_match_threshold=0.09\nvt_normalisation=0.1\nvt_patch_normalise=11\n"
           "vt_min_patch_normalisation_std=0.12\nvt_panoramic=1\nvt_max_templates=14\n"
           "pc_dim_xy=15\npc_dim_th=16\npc_w_e_dim=17\npc_w_i_dim=18\npc_w_e_var=1.9\n"
           "pc_w_i_var=2.0\npc_global_inhib=0.21\nvt_active_decay=2.2\n"
           "pc_vt_inject_energy=0.23\npc_vt_restore=0.24\npc_cell_x_size=2.5\n"
           "exp_delta_pc_threshold=2.6\npc_vt_no_inject_newest=27\n"
           "exp_correction=0.28\nexp_loops=29\nexp_initial_em_deg=30.5\n"
           "exp_max_experiences=31\nexp_max_links=32\nexp_relax_max_updates=45\nexp_peer_correction=0.46\n"
           "exp_stay_on_same_view=0\nexp_join_view_turn=1\n"
           "[visual_odometry]\n"
           "vtrans_image_x_min=33\nvtrans_image_x_max=34\nvtrans_image_y_min=35\n"
           "vtrans_image_y_max=36\nvrot_image_x_min=37\nvrot_image_x_max=38\n"
           "vrot_image_y_min=39\nvrot_image_y_max=40\ncamera_fov_deg=41\ncamera_hz=42\n"
           "vtrans_scaling=43\nvtrans_max=44\n";
    TempDir dir;
    const Loaded r = load_text(dir, "fields.ini", ini.str());
    ASSERT_TRUE(r.ok) << r.error;
    const Params& p = r.config.params;
    EXPECT_EQ(p.lv.image_crop_x_min, 1);
    EXPECT_EQ(p.lv.image_crop_x_max, 2);
    EXPECT_EQ(p.lv.image_crop_y_min, 3);
    EXPECT_EQ(p.lv.image_crop_y_max, 4);
    EXPECT_EQ(p.lv.template_x_size, 5);
    EXPECT_EQ(p.lv.template_y_size, 6);
    EXPECT_EQ(p.lv.vt_shift_match, 7);
    EXPECT_EQ(p.lv.vt_step_match, 8);
    EXPECT_DOUBLE_EQ(p.lv.vt_match_threshold, 0.09);
    EXPECT_DOUBLE_EQ(p.lv.vt_normalisation, 0.1);
    EXPECT_EQ(p.lv.vt_patch_normalise, 11);
    EXPECT_DOUBLE_EQ(p.lv.vt_min_patch_normalisation_std, 0.12);
    EXPECT_EQ(p.lv.vt_panoramic, 1);
    EXPECT_EQ(p.lv.vt_max_templates, 14u);
    EXPECT_EQ(p.pc.pc_dim_xy, 15);
    EXPECT_EQ(p.pc.pc_dim_th, 16);
    EXPECT_EQ(p.pc.pc_w_e_dim, 17);
    EXPECT_EQ(p.pc.pc_w_i_dim, 18);
    EXPECT_DOUBLE_EQ(p.pc.pc_w_e_var, 1.9);
    EXPECT_DOUBLE_EQ(p.pc.pc_w_i_var, 2.0);
    EXPECT_DOUBLE_EQ(p.pc.pc_global_inhib, 0.21);
    EXPECT_DOUBLE_EQ(p.pc.vt_active_decay, 2.2);
    EXPECT_DOUBLE_EQ(p.pc.pc_vt_inject_energy, 0.23);
    EXPECT_DOUBLE_EQ(p.pc.pc_vt_restore, 0.24);
    EXPECT_DOUBLE_EQ(p.pc.pc_cell_x_size, 2.5);
    EXPECT_DOUBLE_EQ(p.pc.exp_delta_pc_threshold, 2.6);
    EXPECT_EQ(p.pc.pc_vt_no_inject_newest, 27);
    EXPECT_DOUBLE_EQ(p.em.exp_correction, 0.28);
    EXPECT_EQ(p.em.exp_loops, 29);
    EXPECT_DOUBLE_EQ(p.em.exp_initial_em_deg, 30.5);
    EXPECT_EQ(p.em.exp_max_experiences, 31u);
    EXPECT_EQ(p.em.exp_max_links, 32u);
    EXPECT_EQ(p.em.exp_relax_max_updates, 45u);
    EXPECT_DOUBLE_EQ(p.em.exp_peer_correction, 0.46);
    EXPECT_EQ(p.em.exp_stay_on_same_view, 0);
    EXPECT_EQ(p.em.exp_join_view_turn, 1);
    EXPECT_EQ(p.vo.vtrans_image_x_min, 33);
    EXPECT_EQ(p.vo.vtrans_image_x_max, 34);
    EXPECT_EQ(p.vo.vtrans_image_y_min, 35);
    EXPECT_EQ(p.vo.vtrans_image_y_max, 36);
    EXPECT_EQ(p.vo.vrot_image_x_min, 37);
    EXPECT_EQ(p.vo.vrot_image_x_max, 38);
    EXPECT_EQ(p.vo.vrot_image_y_min, 39);
    EXPECT_EQ(p.vo.vrot_image_y_max, 40);
    EXPECT_DOUBLE_EQ(p.vo.camera_fov_deg, 41.0);
    EXPECT_DOUBLE_EQ(p.vo.camera_hz, 42.0);
    EXPECT_DOUBLE_EQ(p.vo.vtrans_scaling, 43.0);
    EXPECT_DOUBLE_EQ(p.vo.vtrans_max, 44.0);
}

TEST(Config, TomlFormat) {
    TempDir dir;
    const Loaded r = load_text(dir, "run.toml",
                               "# comment\n"
                               "[general]\n"
                               "topic_root = \"irat_red\"\n"
                               "[ratslam]\n"
                               "pc_dim_xy = 11\n"
                               "vt_match_threshold = 0.03\n"
                               "pc_cell_x_size = 2          # an integer is fine for a real\n"
                               "exp_initial_em_deg = -140.5\n"
                               "vt_max_templates = 4000000000\n"
                               "[visual_odometry]\n"
                               "vtrans_image_x_max = -1\n"
                               "camera_fov_deg = 53.0\n");
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_EQ(r.config.general.topic_root, "irat_red");
    EXPECT_EQ(r.config.params.pc.pc_dim_xy, 11);
    EXPECT_DOUBLE_EQ(r.config.params.lv.vt_match_threshold, 0.03);
    EXPECT_DOUBLE_EQ(r.config.params.pc.pc_cell_x_size, 2.0);
    EXPECT_DOUBLE_EQ(r.config.params.em.exp_initial_em_deg, -140.5);
    EXPECT_EQ(r.config.params.lv.vt_max_templates, 4000000000u);
    EXPECT_DOUBLE_EQ(r.config.params.vo.camera_fov_deg, 53.0);
    EXPECT_EQ(r.config.params.pc.pc_dim_th, 36);
}

TEST(Config, IniSyntaxDetails) {
    TempDir dir;
    const Loaded r = load_text(dir, "details.cfg",
                               "\xEF\xBB\xBF# byte-order mark, then a comment\r\n"
                               "; another comment\r\n"
                               "  [ ratslam ]  \r\n"
                               "\t pc_dim_xy\t=\t13   ; inline comment\r\n"
                               "vt_match_threshold=+0.5e-1 # inline comment\r\n"
                               "exp_initial_em_deg = -90\r\n"
                               "[draw]\r\n"
                               "media_path = ../src/media#not-a-comment\r\n"
                               "[general]\r\n"
                               "topic_root = /a/b/\r\n");
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_EQ(r.config.params.pc.pc_dim_xy, 13);
    EXPECT_DOUBLE_EQ(r.config.params.lv.vt_match_threshold, 0.05);
    EXPECT_DOUBLE_EQ(r.config.params.em.exp_initial_em_deg, -90.0);
    EXPECT_EQ(r.config.general.topic_root, "/a/b/");
}

TEST(Config, LoadIntoParamsKeepsGivenValues) {
    TempDir dir;
    const std::string path = dir / "partial.ini";
    write_text(path, "[ratslam]\npc_dim_xy=5\n");
    Params p;
    p.pc.pc_dim_th = 12;  // not in the file: must stay
    std::string error;
    ASSERT_TRUE(load_config(path, p, error)) << error;
    EXPECT_EQ(p.pc.pc_dim_xy, 5);
    EXPECT_EQ(p.pc.pc_dim_th, 12);
}

struct ErrorCase {
    const char* what;
    const char* text;
    const char* expected;  // the whole message after "PATH:"
};

void check_errors(const std::string& file_name, const std::vector<ErrorCase>& cases) {
    TempDir dir;
    for (const ErrorCase& c : cases) {
        Config before;
        before.params.pc.pc_dim_th = 99;
        const std::string path = dir / file_name;
        write_text(path, c.text);
        Config out = before;
        std::string error;
        EXPECT_FALSE(load_config(path, out, error)) << c.what;
        EXPECT_EQ(error, path + ":" + c.expected) << c.what;
        expect_params_equal(out, before);  // unchanged on failure
    }
}

TEST(ConfigErrors, Ini) {
    check_errors(
        "config.ini",
        {
            {"non-numeric (the example of the brief)",
             "[general]\ntopic_root=x\n\n[ratslam]\n# 5\n# 6\n# 7\n# 8\n# 9\n# 10\n\npc_dim_xy = abc\n",
             "12: key 'pc_dim_xy': expected an integer >= 3, got 'abc'"},
            {"unknown key", "[ratslam]\npc_dim_z = 3\n",
             "2: unknown key 'pc_dim_z' in section [ratslam]"},
            {"wrong section", "[ratslam]\n\n[visual_odometry]\npc_dim_xy = 30\n",
             "4: key 'pc_dim_xy' belongs in section [ratslam], not [visual_odometry]"},
            {"draw key elsewhere", "[ratslam]\nenable=1\n",
             "2: key 'enable' belongs in section [draw], not [ratslam]"},
            {"unknown draw key", "[draw]\nenable=1\nfullscreen=1\n",
             "3: unknown key 'fullscreen' in section [draw]"},
            {"out of range", "[ratslam]\npc_dim_xy = 2\n",
             "2: key 'pc_dim_xy': expected an integer >= 3, got '2'"},
            {"negative threshold", "[ratslam]\nvt_match_threshold = -0.1\n",
             "2: key 'vt_match_threshold': expected a number >= 0, got '-0.1'"},
            {"zero cell size", "[ratslam]\npc_cell_x_size = 0\n",
             "2: key 'pc_cell_x_size': expected a number > 0, got '0'"},
            {"too many match threads", "[ratslam]\nvt_match_threads = 65\n",
             "2: key 'vt_match_threads': expected an integer in [0, 64], got '65'"},
            {"panoramic flag", "[ratslam]\nvt_panoramic = 2\n",
             "2: key 'vt_panoramic': expected 0 or 1, got '2'"},
            {"correction", "[ratslam]\nexp_correction = 1.5\n",
             "2: key 'exp_correction': expected a number in [0, 1], got '1.5'"},
            {"peer correction", "[ratslam]\nexp_peer_correction = -0.1\n",
             "2: key 'exp_peer_correction': expected a number in [0, 1], got '-0.1'"},
            {"join view turn", "[ratslam]\nexp_join_view_turn = 2\n",
             "2: key 'exp_join_view_turn': expected 0 or 1, got '2'"},
            {"crop max 0", "[ratslam]\nimage_crop_x_max = 0\n",
             "2: key 'image_crop_x_max': expected -1 or an integer >= 1, got '0'"},
            {"integer given 1.5", "[ratslam]\ntemplate_x_size = 1.5\n",
             "2: key 'template_x_size': expected an integer >= 1, got '1.5'"},
            {"integer overflow", "[ratslam]\nexp_loops = 99999999999\n",
             "2: key 'exp_loops': expected an integer >= 0, got '99999999999'"},
            {"unsigned negative", "[ratslam]\nexp_max_links = -5\n",
             "2: key 'exp_max_links': expected an integer >= 1, got '-5'"},
            {"empty value", "[ratslam]\nexp_loops =\n",
             "2: key 'exp_loops': expected an integer >= 0, got ''"},
            {"nan", "[visual_odometry]\ncamera_hz = nan\n",
             "2: key 'camera_hz': expected a number > 0, got 'nan'"},
            {"inf", "[ratslam]\nvt_normalisation = inf\n",
             "2: key 'vt_normalisation': expected a number >= 0, got 'inf'"},
            {"trailing junk", "[ratslam]\npc_dim_xy = 30 cells\n",
             "2: key 'pc_dim_xy': expected an integer >= 3, got '30 cells'"},
            {"duplicate", "[ratslam]\npc_dim_xy = 30\nexp_loops=1\npc_dim_xy = 31\n",
             "4: key 'pc_dim_xy': duplicate (first given on line 2)"},
            {"duplicate across reopened section",
             "[ratslam]\npc_dim_xy = 30\n[draw]\n[ratslam]\npc_dim_xy = 30\n",
             "5: key 'pc_dim_xy': duplicate (first given on line 2)"},
            {"malformed line", "[ratslam]\npc_dim_xy 30\n",
             "2: malformed line, expected 'key=value' or '[section]', got 'pc_dim_xy 30'"},
            {"missing key", "[ratslam]\n= 30\n",
             "2: malformed line, expected 'key=value' or '[section]', got '= 30'"},
            {"unterminated section", "[ratslam\n",
             "1: malformed section header '[ratslam'"},
            {"unknown section", "[ratslam]\n[posecells]\n",
             "2: unknown section [posecells] (expected [general], [ratslam], [visual_odometry] "
             "or [draw])"},
            {"outside any section", "pc_dim_xy = 30\n",
             "1: key 'pc_dim_xy' outside any section (it belongs in [ratslam])"},
        });
}

TEST(ConfigErrors, Toml) {
    check_errors(
        "config.toml",
        {
            {"unknown key", "[ratslam]\npc_dim_z = 3\n",
             "2: unknown key 'pc_dim_z' in section [ratslam]"},
            {"wrong section", "[visual_odometry]\ncamera_hz = 10\npc_dim_xy = 30\n",
             "3: key 'pc_dim_xy' belongs in section [ratslam], not [visual_odometry]"},
            {"string for a number", "[ratslam]\npc_dim_xy = \"abc\"\n",
             "2: key 'pc_dim_xy': expected an integer >= 3, got 'abc'"},
            {"out of range", "[ratslam]\n\npc_dim_xy = 1\n",
             "3: key 'pc_dim_xy': expected an integer >= 3, got '1'"},
            {"integer given 1.5", "[ratslam]\ntemplate_y_size = 1.5\n",
             "2: key 'template_y_size': expected an integer >= 1, got '1.5'"},
            {"integer given 3.0", "[ratslam]\npc_dim_xy = 3.0\n",
             "2: key 'pc_dim_xy': expected an integer >= 3, got '3.0'"},
            {"integer given a bool", "[ratslam]\nvt_panoramic = true\n",
             "2: key 'vt_panoramic': expected 0 or 1, got 'true'"},
            {"nan", "[visual_odometry]\nvtrans_max = nan\n",
             "2: key 'vtrans_max': expected a number >= 0, got 'nan'"},
            {"number for a string", "[general]\ntopic_root = 3\n",
             "2: key 'topic_root': expected a string, got '3'"},
            {"unknown section", "[posecells]\npc_dim_xy = 3\n",
             "1: unknown section [posecells] (expected [general], [ratslam], [visual_odometry] "
             "or [draw])"},
            {"outside any section", "pc_dim_xy = 30\n",
             "1: key 'pc_dim_xy' outside any section (it belongs in [ratslam])"},
            {"first error in file order",
             "[visual_odometry]\nzzz = 1\n[ratslam]\naaa = 2\n",
             "2: unknown key 'zzz' in section [visual_odometry]"},
        });
}

TEST(ConfigErrors, TomlSyntaxAndDuplicates) {
    TempDir dir;
    const std::string path = dir / "bad.toml";
    std::string error;
    Params p;
    write_text(path, "[ratslam]\npc_dim_xy = 30\npc_dim_xy = 31\n");
    EXPECT_FALSE(load_config(path, p, error));
    EXPECT_THAT(error, HasSubstr(path + ":3: "));
    EXPECT_THAT(error, HasSubstr("'pc_dim_xy'"));

    write_text(path, "[ratslam]\npc_dim_xy = \n");
    EXPECT_FALSE(load_config(path, p, error));
    EXPECT_THAT(error, HasSubstr(path + ":2: "));
}

TEST(ConfigErrors, MissingFile) {
    TempDir dir;
    const std::string path = dir / "nope.ini";
    Params p;
    std::string error;
    EXPECT_FALSE(load_config(path, p, error));
    EXPECT_THAT(error, HasSubstr(path));
}

TEST(Config, SaveTomlRoundTrips) {
    Config c;
    c.general.topic_root = "with \"quotes\" and \\ backslash";
    c.params.lv.vt_match_threshold = 0.1 + 0.2;  // not representable in few digits
    c.params.pc.pc_global_inhib = 2e-5;
    c.params.pc.pc_cell_x_size = 3.0;
    c.params.lv.vt_max_templates = 4000000000u;
    c.params.em.exp_initial_em_deg = -1.0 / 3.0;
    std::ostringstream os;
    save_config_toml(c, os);
    const std::string text = os.str();
    for (const ConfigKey& key : config_keys()) {
        if (key.type() == ValueType::Ignored) continue;
        std::string needle(1, '\n');
        needle += key.name;
        needle += " = ";
        EXPECT_THAT(text, HasSubstr(needle)) << key.name;
    }
    Config back;
    std::string error;
    ASSERT_TRUE(parse_config_toml(text, "saved.toml", back, error)) << error << "\n" << text;
    expect_params_equal(back, c);
    EXPECT_EQ(back.general.topic_root, c.general.topic_root);
    EXPECT_EQ(back.params.lv.vt_match_threshold, c.params.lv.vt_match_threshold);  // exact
    EXPECT_EQ(back.params.em.exp_initial_em_deg, c.params.em.exp_initial_em_deg);

    std::ostringstream params_only;
    save_config_toml(c.params, params_only);
    Config back2;
    ASSERT_TRUE(parse_config_toml(params_only.str(), "saved.toml", back2, error)) << error;
    EXPECT_EQ(back2.params.lv.vt_match_threshold, c.params.lv.vt_match_threshold);
}

TEST(Config, SaveIniRoundTrips) {
    Config c;
    c.general.topic_root = "irat_red";
    c.params.pc.pc_dim_xy = 11;
    c.params.pc.pc_cell_x_size = 0.015;
    std::ostringstream os;
    save_config_ini(c, os);
    Config back;
    std::string error;
    ASSERT_TRUE(parse_config_ini(os.str(), "saved.ini", back, error)) << error << "\n" << os.str();
    expect_params_equal(back, c);
}

TEST(Config, ReferenceListsEveryKey) {
    std::ostringstream os;
    write_config_reference(os);
    const std::string ref = os.str();
    EXPECT_THAT(ref, HasSubstr("| key | section | default |"));
    for (const ConfigKey& key : config_keys()) {
        EXPECT_THAT(ref, HasSubstr("| `" + std::string(key.name) + "` | " +
                                   std::string(key.section) + " | "))
            << key.name;
    }
    EXPECT_THAT(ref, HasSubstr("| `pc_dim_xy` | ratslam | 21 | an integer >= 3 |"));
}

// docs/configuration.md carries the generated table verbatim.
TEST(Config, DocumentationIsUpToDate) {
    const std::string doc = test::read_text(std::string(RATSLAM_SOURCE_DIR) + "/docs/configuration.md");
    ASSERT_FALSE(doc.empty()) << "docs/configuration.md is missing";
    std::ostringstream os;
    write_config_reference(os);
    EXPECT_THAT(doc, HasSubstr(os.str()))
        << "regenerate the table in docs/configuration.md from write_config_reference()";
    EXPECT_THAT(doc, HasSubstr("When an arena is full"));
    EXPECT_THAT(doc, HasSubstr("templates_refused"));
    EXPECT_THAT(doc, HasSubstr("experiences_refused"));
    EXPECT_THAT(doc, HasSubstr("links_refused"));
}

}  // namespace
}  // namespace ratslam::io

namespace ratslam::io {
namespace {

// A run records its configuration atomically and a later run loads it back.
TEST(Config, RecordedConfigurationLoadsBack) {
    Params p;
    GeneralConfig g;
    std::string error;
    ASSERT_TRUE(load_config(kData + "/config_stlucia.txt", p, g, error)) << error;
    std::ostringstream os;
    save_config_toml(Config{p, g}, os);
    TempDir dir;
    const std::string path = dir / "out/config.toml";
    ASSERT_TRUE(make_directories(dir / "out", error)) << error;
    ASSERT_TRUE(write_file_atomic(path, os.str(), error)) << error;
    Config back;
    ASSERT_TRUE(load_config(path, back, error)) << error;
    expect_params_equal(back, Config{p, g});
}

}  // namespace
}  // namespace ratslam::io
