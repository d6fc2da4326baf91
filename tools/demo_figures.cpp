#include "demo_figures.hpp"

#include <algorithm>
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "cli_args.hpp"
#include "format.hpp"

namespace ratslam::tools {

namespace {

struct NamedMode {
    const char* name;
    const ModeFigures DemoFigures::*mode;
};
constexpr NamedMode kModes[] = {{"sequential", &DemoFigures::sequential},
                                {"offline", &DemoFigures::offline},
                                {"fleet", &DemoFigures::fleet}};

nlohmann::ordered_json mode_json(const DemoFigures& d, const ModeFigures& m) {
    nlohmann::ordered_json j;
    j["merged"] = m.merged;
    if (!m.merged) return j;
    j["experiences"] = m.experiences;
    j["rmse_m"] = m.rmse;
    j["change_on_single"] = change_on_single(d, m);
    j["a_part_m"] = m.a_part;
    j["b_part_m"] = m.b_part;
    j["within_single"] = within_single(d, m);
    j["corrects_a"] = corrects_a(d, m);
    return j;
}

nlohmann::ordered_json run_json(const DemoFigures& d) {
    nlohmann::ordered_json j;
    j["scenario"] = d.scenario;
    j["seed"] = d.seed;
    j["wheels"] = d.wheels;
    j["settings"] = d.settings;
    j["single"] = {{"experiences", d.single_experiences}, {"rmse_m", d.single}};
    j["a_alone_m"] = d.a_alone;
    j["b_alone_m"] = d.b_alone;
    j["within_single_bound"] = kWithinSingle;
    for (const NamedMode& n : kModes) j["modes"][n.name] = mode_json(d, d.*n.mode);
    return j;
}

// How the seeds went for one mode.
struct ModeCount {
    std::size_t merged = 0, within = 0, corrects = 0;
    double median_change = 0.0;  // over the seeds that merged
};

ModeCount count(const std::vector<DemoFigures>& runs, const ModeFigures DemoFigures::*mode) {
    ModeCount c;
    std::vector<double> changes;
    for (const DemoFigures& d : runs) {
        const ModeFigures& m = d.*mode;
        if (!m.merged) continue;
        ++c.merged;
        c.within += within_single(d, m) ? 1 : 0;
        c.corrects += corrects_a(d, m) ? 1 : 0;
        changes.push_back(change_on_single(d, m));
    }
    if (!changes.empty()) {
        std::sort(changes.begin(), changes.end());
        const std::size_t h = changes.size() / 2;
        c.median_change = changes.size() % 2 == 1 ? changes[h] : 0.5 * (changes[h - 1] + changes[h]);
    }
    return c;
}

std::string mode_cell(const DemoFigures& d, const ModeFigures& m) {
    if (!m.merged) return "no merge";
    return fmt("%.3f %+4.0f%% A %.3f", m.rmse, 100.0 * change_on_single(d, m), m.a_part);
}

}  // namespace

double change_on_single(const DemoFigures& d, const ModeFigures& m) { return m.rmse / d.single - 1.0; }

bool within_single(const DemoFigures& d, const ModeFigures& m) {
    return m.merged && m.rmse <= (1.0 + kWithinSingle) * d.single;
}

bool corrects_a(const DemoFigures& d, const ModeFigures& m) { return m.merged && m.a_part < d.a_alone; }

std::string figures_json(const DemoFigures& d) { return run_json(d).dump(2) + "\n"; }

std::string seeds_json(const std::vector<DemoFigures>& runs) {
    nlohmann::ordered_json j;
    j["scenario"] = runs.empty() ? std::string() : runs.front().scenario;
    j["wheels"] = runs.empty() ? std::string() : runs.front().wheels;
    j["settings"] = runs.empty() ? std::vector<std::string>() : runs.front().settings;
    j["within_single_bound"] = kWithinSingle;
    j["runs"] = nlohmann::ordered_json::array();
    for (const DemoFigures& d : runs) j["runs"].push_back(run_json(d));
    for (const NamedMode& n : kModes) {
        const ModeCount c = count(runs, n.mode);
        j["summary"][n.name] = {{"seeds", runs.size()},
                                {"merged", c.merged},
                                {"within_single", c.within},
                                {"corrects_a", c.corrects},
                                {"median_change_on_single", c.median_change}};
    }
    return j.dump(2) + "\n";
}

void print_seeds_table(std::FILE* f, const std::vector<DemoFigures>& runs) {
    // A row: its first cells, then one cell per mode (the last one unpadded).
    auto row = [f](const std::string& first, const std::string (&cells)[3]) {
        std::fprintf(f, "  %-27s   %-22s   %-22s   %s\n", first.c_str(), cells[0].c_str(), cells[1].c_str(),
                     cells[2].c_str());
    };
    row(fmt("%6s %9s %9s", "seed", "single", "A alone"), {"sequential", "offline", "fleet"});
    for (const DemoFigures& d : runs)
        row(fmt("%6llu %9.3f %9.3f", d.seed, d.single, d.a_alone),
            {mode_cell(d, d.sequential), mode_cell(d, d.offline), mode_cell(d, d.fleet)});
    const std::size_t n = runs.size();
    ModeCount c[3];
    for (int i = 0; i < 3; ++i) c[i] = count(runs, kModes[i].mode);
    auto counts = [&](const char* what, auto cell) { row(what, {cell(c[0]), cell(c[1]), cell(c[2])}); };
    counts("merged", [n](const ModeCount& m) { return fmt("%zu of %zu", m.merged, n); });
    counts("within 10% of single", [n](const ModeCount& m) { return fmt("%zu of %zu", m.within, n); });
    counts("A's part corrected", [n](const ModeCount& m) { return fmt("%zu of %zu", m.corrects, n); });
    counts("median change", [](const ModeCount& m) {
        return m.merged == 0 ? std::string("-") : fmt("%+.0f%%", 100.0 * m.median_change);
    });
}

bool parse_seed_list(const std::string& text, std::vector<unsigned long long>& seeds) {
    seeds.clear();
    auto add = [&seeds](unsigned long long s) {
        if (seeds.size() >= kMaxSeeds || std::find(seeds.begin(), seeds.end(), s) != seeds.end()) return false;
        seeds.push_back(s);
        return true;
    };
    const std::size_t dash = text.find('-');
    if (dash != std::string::npos) {
        unsigned long long first = 0, last = 0;
        if (!parse_count(text.substr(0, dash), first) || !parse_count(text.substr(dash + 1), last) || last < first ||
            last - first >= kMaxSeeds)
            return false;
        for (unsigned long long k = 0; k <= last - first; ++k) add(first + k);
        return true;
    }
    std::size_t start = 0;
    while (true) {
        const std::size_t comma = text.find(',', start);
        unsigned long long s = 0;
        if (!parse_count(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start), s) ||
            !add(s))
            return false;
        if (comma == std::string::npos) return true;
        start = comma + 1;
    }
}

}  // namespace ratslam::tools
