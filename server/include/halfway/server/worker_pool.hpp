#pragma once

#include <halfway/renderer/gl_context.hpp>
#include <halfway/server/job_queue.hpp>

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace halfway::server {

// N render threads over one job_queue. Each thread creates its OWN gl_context and
// scene_renderer, uses them for every job it takes and destroys them before it ends: a context
// is current on one thread only (gl_context.hpp), so the thread is the owner and nothing else
// ever touches GL. Encoding runs on the same thread right after the read-back, on the image in
// host memory; no GL call happens during it.
//
// A renderer that reports itself unusable after a job (context lost, out of memory) is
// destroyed and a fresh one created before the next job; the failed job gets render_failed.
class worker_pool {
public:
    worker_pool(job_queue& queue, unsigned count, renderer::context_options options);
    // Joins the threads; close the queue first or this waits for a close that never comes.
    ~worker_pool();
    worker_pool(const worker_pool&) = delete;
    worker_pool& operator=(const worker_pool&) = delete;

    // Starts the threads and waits until each has tried once to create its context. Returns
    // how many succeeded; the errors of those that did not are in start_errors().
    unsigned start();
    // Waits for every thread to end (after queue.close(): once the queue is drained).
    void join();

    unsigned size() const { return count_; }
    // Workers holding a usable renderer right now.
    unsigned ready_count() const;
    // Workers running a job right now.
    unsigned busy_count() const { return busy_.load(); }
    // What the first context created reports (empty strings before any).
    renderer::backend_info backend() const;
    std::vector<std::string> start_errors() const;

private:
    void run(unsigned index);

    job_queue& queue_;
    const unsigned count_;
    const renderer::context_options options_;
    std::vector<std::thread> threads_;
    // One flag per worker, written by its thread, read by /readyz on the I/O thread.
    std::unique_ptr<std::atomic<bool>[]> ready_;
    std::atomic<unsigned> busy_{0};

    mutable std::mutex mutex_; // guards everything below
    std::condition_variable started_changed_;
    unsigned started_ = 0;
    std::optional<renderer::backend_info> backend_;
    std::vector<std::string> start_errors_;
};

} // namespace halfway::server
