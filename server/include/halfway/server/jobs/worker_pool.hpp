#pragma once

#include <halfway/renderer/gl/gl_context.hpp>
#include <halfway/renderer/gl/scene_renderer.hpp>
#include <halfway/server/jobs/fault_injection.hpp>
#include <halfway/server/jobs/job_queue.hpp>
#include <halfway/server/ops/metrics.hpp>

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
    // Objects of more triangles are drawn in batches of this many, so that a job that ends
    // while it renders (its deadline, its client gone) stops within about two batches
    // (renderer::render_options::draw_batch_triangles); 0: never in batches.
    std::uint32_t draw_batch_triangles = renderer::render_options::default_draw_batch_triangles;
    // A render running longer than this is hung: its worker is marked not ready, the job
    // answers 500 render_failed, and a new thread with a new context takes the worker's place.
    std::chrono::milliseconds render_timeout{60'000};
    // Instead of replacing a hung worker, log and end the process with exit_render_hung
    // (server.hpp), for a supervisor to restart.
    bool abort_on_hang = false;
    // How much lower than the process's a worker thread's scheduling priority is (a nice
    // increment, 0..19; as nginx's worker_priority), taken once its first context exists, so
    // that the threads Mesa made for it keep the process's. llvmpipe rasterises every
    // context's frames on one pool of threads per process, the bottleneck of every frame; the
    // workers' own CPU work (the prediction, the encode) then fills that pool's idle time
    // rather than taking its cores (docs/performance.md has the measured gain).
    int nice_increment = 10;
    // Testing aids (docs/daemon.md, fault_injection.hpp): the faults to inject, none by default.
    fault_plan faults;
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
// after the deadline, or after someone else ended the job, is discarded. A render whose job
// ends while it runs (someone else finished the ticket, or its deadline passed) is stopped at
// the renderer's next boundary (render_options::should_stop) and the worker takes the next
// job.
//
// Faults stay in their job: any exception while a job is handled (render, encode, the job's
// completion) fails that job with render_failed, once, through its ticket; a renderer the
// fault may have left in an unknown state is replaced, and the thread goes on.
//
// The watchdog: one more thread looks at every worker's running job. A render past
// options.render_timeout (the watched part runs from taking the job to the end of its
// read-back) is hung: the worker is marked not ready, the hang is logged, its job is failed
// with render_failed (its client gets a 500 now rather than waiting for its deadline), and a
// new thread, with a new context, takes the worker's place, so the pool keeps its size. The
// hung thread is detached and abandoned: everything it shares is in its own worker_slot (held
// by shared_ptr), and if its render ever returns it sees that it was abandoned and ends
// without touching anything else (the ticket decided the job already; its result is dropped).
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
    struct worker_slot;
    class worker_thread;

    // The body of one worker thread; `initial`: one of those start() waits for.
    void run(unsigned index, std::shared_ptr<worker_slot> slot, bool initial);
    // A worker thread's first try at a renderer is over (`error` empty: it has one): counted
    // for start() when `initial`, else logged when it failed.
    void report_first_renderer(unsigned index, bool initial, const std::string& error);
    // A worker thread ends (not one the watchdog abandoned): join() waits for the last.
    void end_thread();
    // The canary's verdict for this renderer ("" = pass), counted in the metrics; `faults` may
    // fail a canary that passed, after start-up.
    std::string run_canary(renderer::scene_renderer& renderer,
                           fault_injector::worker_faults& faults);
    // The watchdog thread's body, and what it does to one worker found hung.
    void watch();
    void give_up_on(unsigned index, const std::shared_ptr<worker_slot>& slot, double ran_ms);
    // Ends a job that this worker decided: counts it and hands it to its completion. A
    // completion that throws is called once more with render_failed; `fail_completion`: the
    // first call throws on purpose (fault_point::complete).
    void deliver(render_job& job, job_outcome outcome, bool fail_completion);

    job_queue& queue_;
    const unsigned count_;
    const worker_options options_;
    metrics_registry& metrics_;
    std::atomic<unsigned> busy_{0};
    fault_injector faults_;

    mutable std::mutex mutex_; // guards everything below
    // One slot and thread per worker; the watchdog puts a new pair in place of a hung one.
    std::vector<std::shared_ptr<worker_slot>> slots_;
    std::vector<std::thread> threads_;
    // Worker threads not ended and not abandoned: join() waits for 0.
    unsigned live_threads_ = 0;
    std::condition_variable threads_changed_;
    bool stopping_ = false; // join() has begun: the watchdog ends
    std::thread watchdog_;
    std::condition_variable started_changed_;
    unsigned started_ = 0;
    std::optional<renderer::backend_info> backend_;
    std::vector<std::string> start_errors_;
};

} // namespace halfway::server
