#include "ratslam/worker_pool.hpp"

namespace ratslam {

WorkerPool::WorkerPool(unsigned parts) {
    const unsigned workers = parts > 1 ? parts - 1 : 0;
    workers_.reserve(workers);
    try {
        for (unsigned w = 0; w < workers; ++w) workers_.emplace_back([this, w] { work(w + 1); });
    } catch (...) {
        stop_and_join();  // the threads already started
        throw;
    }
}

WorkerPool::~WorkerPool() { stop_and_join(); }

void WorkerPool::stop_and_join() noexcept {
    {
        const std::lock_guard<std::mutex> lock(mutex_);
        stop_ = true;
    }
    start_.notify_all();
    for (std::thread& t : workers_)
        if (t.joinable()) t.join();
}

void WorkerPool::work(unsigned part) noexcept {
    std::uint64_t seen = 0;
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
        start_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        const Task task = task_;
        void* const context = context_;
        lock.unlock();
        task(context, part);
        lock.lock();
        if (--pending_ == 0) done_.notify_one();
    }
}

bool WorkerPool::run(Task task, void* context) noexcept {
    if (busy_.exchange(true, std::memory_order_acquire)) return false;
    if (!workers_.empty()) {
        {
            const std::lock_guard<std::mutex> lock(mutex_);
            task_ = task;
            context_ = context;
            pending_ = static_cast<unsigned>(workers_.size());
            ++generation_;
        }
        start_.notify_all();
    }
    task(context, 0);
    if (!workers_.empty()) {
        std::unique_lock<std::mutex> lock(mutex_);
        done_.wait(lock, [&] { return pending_ == 0; });
    }
    busy_.store(false, std::memory_order_release);
    return true;
}

}  // namespace ratslam
