// Bandwidth per robot of peer-to-peer sharing at 10 frames per second
// (docs/network.md): robots each offer, per frame, one 60x10 8-bit template
// (the St Lucia / OpenRatSLAM template size), one experience and one link, on
// a simulated network; every byte each robot sends is counted (headers,
// tags, summaries, pulls and pull answers included).
//   ratslam_net_bandwidth [robots] [seconds]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include "ratslam/net/node.hpp"
#include "sim_network.hpp"

using namespace ratslam;
using namespace ratslam::net;

namespace {

constexpr std::uint32_t kW = 60, kH = 10;

// A smooth view that drifts from frame to frame, with sensor noise: what a
// downsampled, normalised camera patch looks like, roughly.
std::vector<std::uint8_t> view(std::uint16_t robot, std::uint32_t frame, std::uint32_t& noise) {
    std::vector<std::uint8_t> px(kW * kH);
    const double phase = 0.07 * frame + robot;
    for (std::uint32_t y = 0; y < kH; ++y) {
        for (std::uint32_t x = 0; x < kW; ++x) {
            noise = noise * 1664525u + 1013904223u;
            const double v = 128.0 + 50.0 * std::sin(0.21 * x + phase) + 25.0 * std::cos(0.6 * y + 0.5 * phase) +
                             15.0 * std::sin(0.05 * x * y + 2.0 * phase) + static_cast<double>((noise >> 28) & 7) - 3.5;
            px[y * kW + x] = static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0));
        }
    }
    return px;
}

struct Result {
    double mean_bps = 0, max_bps = 0;
    bool converged = false;
    std::size_t template_body = 0;
};

Result run(std::size_t robots, int seconds, double loss, std::uint32_t seed) {
    Key key;
    for (std::size_t i = 0; i < kKeySize; ++i) key.bytes[i] = static_cast<std::uint8_t>(i + 1);
    sim::LinkModel link;
    link.loss = loss;
    link.max_delay_ms = loss > 0 ? 40 : 1;
    sim::Network net(seed, link);
    const std::uint32_t frames = static_cast<std::uint32_t>(seconds * 10);
    for (std::size_t i = 0; i < robots; ++i) {
        NodeConfig c;
        c.robot = static_cast<std::uint16_t>(i + 1);
        c.session = 0x9E3779B97F4A7C15ull * (i + 1) + seed;
        c.template_cells = kW * kH;
        for (int k = 0; k < 3; ++k) c.capacity[k] = frames + 16;
        c.capacity[3] = 16;
        net.add(std::make_unique<Node>(c, key));
    }
    std::vector<std::uint32_t> noise(robots, 12345);
    TemplateCodec codec(kW * kH, kW * kH);
    std::vector<std::uint8_t> body(2048);
    std::size_t template_bytes = 0;
    const std::int64_t end = std::int64_t{seconds} * 1000;
    for (std::int64_t t = 0; t < end; t += 10) {
        if (t % 100 == 0) {
            const auto f = static_cast<std::uint32_t>(t / 100);
            for (std::size_t i = 0; i < robots; ++i) {
                const auto r = static_cast<std::uint16_t>(i + 1);
                const auto px = view(r, f, noise[i]);
                Delta d;
                d.kind = DeltaKind::Template;
                d.templ.id = {r, f};
                d.templ.mean = 0.5f;
                d.templ.pixels = px.data();
                d.templ.cells = kW * kH;
                template_bytes += encode_delta(d, codec, body);
                net.node(i).offer(d);
                Delta e;
                e.kind = DeltaKind::Experience;
                e.experience.id = {r, f};
                e.experience.template_id = {r, f};
                e.experience.x = 0.1 * f;
                e.experience.t_created = 0.1 * f;
                net.node(i).offer(e);
                Delta l;
                l.kind = DeltaKind::Link;
                l.link.id = {r, f};
                l.link.from = {r, f == 0 ? 0 : f - 1};
                l.link.to = {r, f};
                l.link.d = 0.1;
                l.link.dt = 0.1;
                net.node(i).offer(l);
            }
        }
        net.step(t);
    }
    Result res;
    res.template_body = template_bytes / (robots * frames);
    for (std::size_t i = 0; i < robots; ++i) {
        const double bps = static_cast<double>(net.sent_bytes(i)) / seconds;
        res.mean_bps += bps / static_cast<double>(robots);
        res.max_bps = std::max(res.max_bps, bps);
    }
    // Let the lossy run finish catching up, then check everyone agrees.
    std::int64_t t = end;
    for (; t < end + 20000; t += 10) {
        net.step(t);
        bool same = true;
        for (std::size_t i = 1; i < robots; ++i) same = same && net.node(i).digest() == net.node(0).digest();
        if (same && net.node(0).held_total() == robots * frames * 3) {
            res.converged = true;
            break;
        }
    }
    return res;
}

}  // namespace

int main(int argc, char** argv) {
    const std::size_t robots = argc > 1 ? static_cast<std::size_t>(std::atoi(argv[1])) : 3;
    const int seconds = argc > 2 ? std::atoi(argv[2]) : 60;
    if (robots < 2 || robots > 32 || seconds < 1) {
        std::fprintf(stderr, "usage: ratslam_net_bandwidth [robots 2..32] [seconds]\n");
        return 2;
    }
    std::printf("%zu robots, %d s at 10 frames/s, per frame: one %ux%u template, one experience, one link\n", robots,
                seconds, kW, kH);
    std::printf("| loss | bytes/s sent per robot (mean) | max | template body (zstd) | all agree |\n|---|---|---|---|---|\n");
    for (double loss : {0.0, 0.1, 0.3}) {
        const Result r = run(robots, seconds, loss, 1);
        std::printf("| %.0f%% | %.0f | %.0f | %zu B of %u | %s |\n", loss * 100, r.mean_bps, r.max_bps, r.template_body,
                    kW * kH, r.converged ? "yes" : "NO");
    }
    return 0;
}
