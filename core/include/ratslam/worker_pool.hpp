// A fixed pool of worker threads for the per-frame path.
//
// The threads are created once, in the constructor, and joined in the
// destructor. run() hands every thread one part of a job, does part 0 on the
// calling thread and returns when all parts are done; it does not allocate,
// does not throw and has no queue (one job at a time). Template matching
// (LocalView::match, vt_match_threads) is its user.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

namespace ratslam {

class WorkerPool {
public:
    // One part of a job: part is 0 .. parts() - 1. Must not throw.
    using Task = void (*)(void* context, unsigned part) noexcept;

    // `parts` threads of work in all: the caller plus parts - 1 workers
    // (parts >= 1; 1 = no worker thread). Throws std::system_error when a
    // thread cannot be started (nothing is left running then).
    explicit WorkerPool(unsigned parts);
    ~WorkerPool();
    WorkerPool(const WorkerPool&) = delete;
    WorkerPool& operator=(const WorkerPool&) = delete;

    unsigned parts() const { return static_cast<unsigned>(workers_.size()) + 1u; }

    // Runs task(context, p) for every part p, part 0 on the calling thread,
    // and returns true once all have finished (everything they wrote is then
    // visible to the caller). Returns false without running anything when
    // another thread is inside run() on this pool at the same time: the
    // caller then does the work itself.
    bool run(Task task, void* context) noexcept;

private:
    void work(unsigned part) noexcept;
    void stop_and_join() noexcept;

    std::mutex mutex_;
    std::condition_variable start_;  // workers wait here for a new generation
    std::condition_variable done_;   // the caller waits here for pending_ == 0
    std::uint64_t generation_ = 0;   // one per job
    unsigned pending_ = 0;           // workers still busy with the current job
    bool stop_ = false;
    Task task_ = nullptr;
    void* context_ = nullptr;
    std::atomic<bool> busy_{false};  // a run() is in progress
    std::vector<std::thread> workers_;
};

}  // namespace ratslam
