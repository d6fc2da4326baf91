// Snapshots in the state directory: naming, rotation, and what happens to a
// damaged one.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "daemon_harness.hpp"
#include "ratslam/engine.hpp"
#include "ratslam/map_file.hpp"
#include "snapshots.hpp"

namespace ratslam::daemon {
namespace {

namespace fs = std::filesystem;
using daemon_test::read_text;
using daemon_test::TempDir;
using daemon_test::write_text;

constexpr int kW = 64, kH = 48;

Params small_params(int pc_dim_xy = 30) {
    Params p;
    p.lv.template_x_size = 32;
    p.lv.template_y_size = 12;
    p.lv.vt_shift_match = 4;
    p.pc.pc_dim_xy = pc_dim_xy;
    return p;
}

// Drives the engine through `frames` textured frames (each different).
void run_frames(Engine& engine, int frames) {
    std::vector<std::uint8_t> pixels(kW * kH);
    for (int i = 0; i < frames; ++i) {
        const auto f = static_cast<int>(engine.robot().counters().frames);
        for (int y = 0; y < kH; ++y)
            for (int x = 0; x < kW; ++x)
                pixels[static_cast<std::size_t>(y * kW + x)] =
                    static_cast<std::uint8_t>((x * 7 + y * 13 + f * 5 + ((x * y) % 17) * 3) & 0xff);
        const ImageView view{pixels.data(), kW, kH, kW};
        const Odometry odo{0.5, 0.1};
        engine.process(view, 0.1 * f, &odo);
    }
}

std::string snapshot_of(Engine& engine, const TempDir& dir, int keep = 3, const FleetState& fleet = {}) {
    std::string name, error;
    EXPECT_TRUE(write_snapshot(dir.path().string(), engine.robot(), fleet, kW, kH, keep, name, error)) << error;
    return name;
}

TEST(Snapshots, NamesCarryTheFrameCountAndSortNewestFirst) {
    EXPECT_EQ(snapshot_name(42), "map-000042.rsm");
    EXPECT_EQ(snapshot_name(1234567), "map-1234567.rsm");
    std::uint64_t frames = 0;
    EXPECT_TRUE(parse_snapshot_name("map-1234567.rsm", frames));
    EXPECT_EQ(frames, 1234567u);
    for (const char* junk : {"map-.rsm", "map-12a.rsm", "map-000010.rsm.corrupt", ".map-000010.rsm.tmp.1.0", "x.rsm"})
        EXPECT_FALSE(parse_snapshot_name(junk, frames)) << junk;

    TempDir dir;
    for (const char* f : {"map-000010.rsm", "map-1000000.rsm", "map-000200.rsm", "map-000300.rsm.corrupt", "notes.txt"})
        write_text(dir / f, "x");
    EXPECT_EQ(list_snapshots(dir.path().string()),
              (std::vector<std::string>{"map-1000000.rsm", "map-000200.rsm", "map-000010.rsm"}));
}

TEST(Snapshots, TemporaryFilesOfInterruptedWritesAreRemovedAndNothingElse) {
    TempDir dir;
    const char* keep[] = {"map-000010.rsm", "map-000010.rsm.corrupt", ".other.tmp.1.2", "notes.tmp"};
    for (const char* f : keep) write_text(dir / f, "x");
    write_text(dir / ".map-000012.rsm.tmp.77.0.12345", "half a map");
    EXPECT_EQ(remove_interrupted_writes(dir.path().string()), 1);
    EXPECT_FALSE(fs::exists(dir / ".map-000012.rsm.tmp.77.0.12345"));
    for (const char* f : keep) EXPECT_TRUE(fs::exists(dir / f)) << f;
}

TEST(Snapshots, OnlyTheNewestFewAreKept) {
    TempDir dir;
    Engine engine(small_params(), 0, kW, kH);
    for (int i = 0; i < 5; ++i) {
        run_frames(engine, 2);
        snapshot_of(engine, dir, 3);
    }
    EXPECT_EQ(list_snapshots(dir.path().string()),
              (std::vector<std::string>{"map-000010.rsm", "map-000008.rsm", "map-000006.rsm"}));
}

TEST(Snapshots, NewestIsRestoredExactly) {
    TempDir dir;
    Engine engine(small_params(), 0, kW, kH);
    run_frames(engine, 4);
    snapshot_of(engine, dir);
    run_frames(engine, 4);
    const std::string name = snapshot_of(engine, dir);

    Engine restored(small_params(), 0, kW, kH);
    Loaded loaded;
    FleetState fleet;
    std::string error;
    ASSERT_EQ(load_newest(dir.path().string(), restored.robot(), kW, kH, loaded, fleet, error), LoadResult::kLoaded) << error;
    EXPECT_EQ(loaded.name, name);
    EXPECT_EQ(loaded.frames, 8u);
    EXPECT_TRUE(loaded.set_aside.empty());
    EXPECT_EQ(encode_map(restored.robot(), kW, kH), encode_map(engine.robot(), kW, kH));
    EXPECT_TRUE(fleet.merged.empty());
}

// A fleet robot's snapshot holds which peers it merged, and how.
TEST(Snapshots, AFleetRobotsStateComesBackWithItsMap) {
    TempDir dir;
    Engine engine(small_params(), 0, kW, kH);
    run_frames(engine, 4);
    FleetState state;
    state.next_merge_seq = 1;
    MergeTransform t = identity_transform(30, 36);
    t.tx = 2.5;
    t.rot = 0.3;
    state.merged.push_back({3, t});
    MergeDelta event;
    event.id = GlobalId{0, 0};
    event.merged = 3;
    event.transform = t;
    state.own_events.push_back(event);
    snapshot_of(engine, dir, 3, state);

    Engine restored(small_params(), 0, kW, kH);
    Loaded loaded;
    FleetState fleet;
    std::string error;
    ASSERT_EQ(load_newest(dir.path().string(), restored.robot(), kW, kH, loaded, fleet, error), LoadResult::kLoaded)
        << error;
    EXPECT_EQ(encode_map(restored.robot(), kW, kH, &fleet), encode_map(engine.robot(), kW, kH, &state));
    ASSERT_EQ(fleet.merged.size(), 1u);
    EXPECT_EQ(fleet.merged[0].robot, 3u);
    EXPECT_EQ(fleet.merged[0].to_own.tx, 2.5);
}

void flip_a_byte(const fs::path& file) {
    std::string bytes = read_text(file);
    bytes[bytes.size() / 2] = static_cast<char>(bytes[bytes.size() / 2] ^ 0x40);
    write_text(file, bytes);
}

TEST(Snapshots, CorruptNewestIsSetAsideAndThePreviousOneLoaded) {
    TempDir dir;
    Engine engine(small_params(), 0, kW, kH);
    run_frames(engine, 5);
    const std::string older = snapshot_of(engine, dir);
    const std::string older_bytes = read_text(dir / older);
    run_frames(engine, 5);
    const std::string newer = snapshot_of(engine, dir);
    flip_a_byte(dir / newer);
    const std::string damaged = read_text(dir / newer);
    write_text(dir / "map-000099.rsm", "");  // truncated to nothing, newer still

    Engine restored(small_params(), 0, kW, kH);
    Loaded loaded;
    FleetState fleet;
    std::string error;
    ASSERT_EQ(load_newest(dir.path().string(), restored.robot(), kW, kH, loaded, fleet, error), LoadResult::kLoaded) << error;
    EXPECT_EQ(loaded.name, older);
    EXPECT_EQ(loaded.frames, 5u);
    EXPECT_EQ(loaded.set_aside.size(), 2u);
    // Set aside, never deleted: the damaged bytes are kept under the new name.
    EXPECT_FALSE(fs::exists(dir / newer));
    EXPECT_EQ(read_text(dir / (newer + ".corrupt")), damaged);
    EXPECT_TRUE(fs::exists(dir / "map-000099.rsm.corrupt"));
    const auto restored_bytes = encode_map(restored.robot(), kW, kH, &fleet);
    EXPECT_EQ(std::string(restored_bytes.begin(), restored_bytes.end()), older_bytes);
}

TEST(Snapshots, EveryOneCorruptMeansANewMap) {
    TempDir dir;
    write_text(dir / "map-000005.rsm", "RATSLAM\x1a garbage");
    Engine restored(small_params(), 0, kW, kH);
    Loaded loaded;
    FleetState fleet;
    std::string error;
    EXPECT_EQ(load_newest(dir.path().string(), restored.robot(), kW, kH, loaded, fleet, error), LoadResult::kNone);
    EXPECT_TRUE(fs::exists(dir / "map-000005.rsm.corrupt"));
    EXPECT_EQ(restored.robot().counters().frames, 0u);
}

// A sound file made with other parameters is a configuration mistake: refuse
// to start, and leave the file as it is.
TEST(Snapshots, SoundSnapshotThatDoesNotFitFailsAndIsLeftAlone) {
    TempDir dir;
    Engine engine(small_params(30), 0, kW, kH);
    run_frames(engine, 3);
    const std::string name = snapshot_of(engine, dir);
    Engine other(small_params(31), 0, kW, kH);
    Loaded loaded;
    FleetState fleet;
    std::string error;
    EXPECT_EQ(load_newest(dir.path().string(), other.robot(), kW, kH, loaded, fleet, error), LoadResult::kFailed);
    EXPECT_NE(error.find(name), std::string::npos) << error;
    EXPECT_TRUE(fs::exists(dir / name));
    EXPECT_FALSE(fs::exists(dir / (name + ".corrupt")));
}

}  // namespace
}  // namespace ratslam::daemon
