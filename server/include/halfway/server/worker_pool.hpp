#pragma once

#include <halfway/renderer/gl_context.hpp>
#include <halfway/renderer/scene_renderer.hpp>
#include <halfway/server/job_queue.hpp>
#include <halfway/server/metrics.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace halfway::server {

// How the workers check themselves, and the faults a test may inject into them.
struct worker_options {
    renderer::context_options context;
    // A worker renders the canary (canary.hpp) when its renderer is made and then at least
    // this often; a renderer that fails it is destroyed and made anew.
    std::chrono::milliseconds canary_interval{30'000};
    // Each worker's scene_renderer geometry cache budget.
    std::uint64_t geometry_cache_bytes = renderer::scene_renderer::default_geometry_cache_bytes;
    // Testing aids (docs/daemon.md), 0 = off. After every Nth job of a worker its renderer is
    // treated as lost: that job answers 500 render_failed and the renderer is replaced.
    std::uint32_t inject_context_loss_every = 0;
    // The first N canaries after start-up are judged failed whatever they draw.
    std::uint32_t inject_canary_failures = 0;
};

// N render threads over one job_queue. Each thread creates its OWN gl_context and
// scene_renderer, uses them for every job it takes and destroys them before it ends: a context
// is current on one thread only (gl_context.hpp), so the thread is the owner and nothing else
// ever touches GL. Encoding runs on the same thread right after the read-back, on the image in
// host memory; no GL call happens during it.
//
// A worker is ready while its renderer exists and passed its last canary. A renderer that
// reports itself unusable after a job (context lost, out of memory, an exception) or fails a
// canary is destroyed and a fresh one created and proven by the canary at once; the job that
// found it broken gets render_failed. A worker that cannot make one tries again at each
// canary time and for each job (which fails meanwhile).
//
// Jobs: a worker ends a job only through its ticket (job_ticket.hpp). A job that ended while
// queued is skipped; one past its deadline when taken is not rendered; a result that comes
// after the deadline, or after someone else ended the job, is discarded.
class worker_pool {
public:
    worker_pool(job_queue& queue, unsigned count, worker_options options,
                metrics_registry& metrics);
    // Joins the threads; close the queue first or this waits for a close that never comes.
    ~worker_pool();
    worker_pool(const worker_pool&) = delete;
    worker_pool& operator=(const worker_pool&) = delete;

    // Starts the threads and waits until each has tried once to create its context and pass
    // the canary. Returns how many succeeded; the errors of those that did not are in
    // start_errors().
    unsigned start();
    // Waits for every thread to end (after queue.close(): once the queue is drained).
    void join();

    unsigned size() const { return count_; }
    // Workers whose renderer passed its last canary.
    unsigned ready_count() const;
    // Workers running a job right now.
    unsigned busy_count() const { return busy_.load(); }
    // The workers' geometry caches together, as of each one's last job.
    std::uint64_t geometry_cache_bytes() const;
    // What the first context created reports (empty strings before any).
    renderer::backend_info backend() const;
    std::vector<std::string> start_errors() const;

private:
    void run(unsigned index);
    // The canary's verdict for this renderer ("" = pass), counted in the metrics.
    std::string run_canary(renderer::scene_renderer& renderer);

    job_queue& queue_;
    const unsigned count_;
    const worker_options options_;
    metrics_registry& metrics_;
    std::vector<std::thread> threads_;
    // One flag per worker, written by its thread, read by /readyz on the I/O thread.
    std::unique_ptr<std::atomic<bool>[]> ready_;
    // The same for each worker's geometry cache size (its renderer is the thread's own).
    std::unique_ptr<std::atomic<std::uint64_t>[]> geometry_bytes_;
    std::atomic<unsigned> busy_{0};
    std::atomic<std::uint32_t> canary_failures_to_inject_;

    mutable std::mutex mutex_; // guards everything below
    std::condition_variable started_changed_;
    unsigned started_ = 0;
    std::optional<renderer::backend_info> backend_;
    std::vector<std::string> start_errors_;
};

} // namespace halfway::server
