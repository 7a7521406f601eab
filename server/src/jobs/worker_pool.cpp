#include <halfway/renderer/prediction/auto_tessellation.hpp>
#include <halfway/server/jobs/worker_pool.hpp>
#include <halfway/server/ops/canary.hpp>
#include <halfway/server/ops/clock.hpp>
#include <halfway/server/ops/exit_status.hpp>
#include <halfway/server/ops/logger.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <iostream>
#include <new>
#include <pthread.h>
#include <stdexcept>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace halfway::server {

namespace {

using clock = std::chrono::steady_clock;

job_outcome deadline_outcome(const render_job& job, double queue_ms, std::string_view what) {
    job_outcome outcome;
    outcome.queue_ms = queue_ms;
    outcome.error = protocol::error_code::deadline_exceeded;
    const auto budget = std::chrono::duration_cast<std::chrono::milliseconds>(
        job.ticket->deadline() - job.enqueued);
    outcome.detail =
        std::string(what) + " past its deadline of " + std::to_string(budget.count()) + " ms";
    return outcome;
}

job_outcome failed_outcome(double queue_ms, std::string detail) {
    job_outcome outcome;
    outcome.queue_ms = queue_ms;
    outcome.error = protocol::error_code::render_failed;
    outcome.detail = std::move(detail);
    return outcome;
}

// What an exception in flight says about itself, for a job's detail.
std::string current_exception_text() {
    try {
        throw;
    } catch (const std::exception& error) {
        return error.what();
    } catch (...) {
        return "an exception of unknown type";
    }
}

// This thread's nice value raised by `increment` over the process's (Linux schedules threads
// one by one, so setpriority on the thread id affects this thread alone), and the thread named
// for top, perf and /proc. A refusal is logged and the worker goes on at the old priority.
void lower_this_threads_priority(unsigned index, int increment) {
    const std::string name = "halfway-w" + std::to_string(index);
    (void)pthread_setname_np(pthread_self(), name.substr(0, 15).c_str());
    if (increment <= 0) {
        return;
    }
    const auto thread = static_cast<id_t>(syscall(SYS_gettid));
    errno = 0;
    const int process_nice = getpriority(PRIO_PROCESS, static_cast<id_t>(getpid()));
    const int wanted = std::min(process_nice + increment, 19);
    if ((process_nice == -1 && errno != 0) || setpriority(PRIO_PROCESS, thread, wanted) != 0) {
        log_event(log_level::warning, "worker_priority",
                  "halfwayd: worker " + std::to_string(index) +
                      ": its priority stays the process's: " + std::strerror(errno),
                  {{"worker", std::int64_t{index}}});
    }
}

// The pool's count of busy workers, held for one job: taken as its render is about to begin,
// given back once when the worker is done with it. A thread the watchdog abandoned lets go
// without giving it back: the watchdog did (give_up_on), and the pool may be gone.
class busy_mark {
public:
    busy_mark() = default;
    busy_mark(const busy_mark&) = delete;
    busy_mark& operator=(const busy_mark&) = delete;
    ~busy_mark() { give_back(); }

    void take(std::atomic<unsigned>& busy) {
        ++busy;
        busy_ = &busy;
    }
    void give_back() {
        if (busy_ != nullptr) {
            --*busy_;
            busy_ = nullptr;
        }
    }
    void abandon() { busy_ = nullptr; }

private:
    std::atomic<unsigned>* busy_ = nullptr;
};

// What a job's render hands on to its encode and its answer.
struct rendered_job {
    double queue_ms = 0;
    job_outcome outcome;
    std::optional<renderer::image> picture;
    bool stopped = false;      // stopped part-way (render_options::should_stop)
    bool render_fault = false; // the render threw: counted once the job is over
};

// How a job's render runs: it stops as soon as the job is no longer this worker's to answer
// (someone else ended its ticket: its client went away, a deadline timer, a DELETE; or its
// deadline passed).
renderer::render_options render_options_for(const render_job& job,
                                            std::uint32_t draw_batch_triangles) {
    const job_ticket& ticket = *job.ticket;
    const auto deadline = ticket.deadline();
    return renderer::render_options{
        .float_samples = renderer::wants_float_samples(job.format),
        .should_stop =
            [&ticket, deadline] {
                return ticket.phase() != job_phase::running || clock::now() >= deadline;
            },
        .draw_batch_triangles = draw_batch_triangles,
    };
}

// What a render that returned tells the job: its timings and cache counts, then its picture,
// or that it stopped part-way, or why it failed. `compiled`: the render compiled a program.
void take_render_result(const render_job& job, renderer::render_result rendered, bool compiled,
                        rendered_job& result) {
    job_outcome& outcome = result.outcome;
    outcome.render_ms = rendered.timings.render_ms + rendered.timings.readback_ms;
    outcome.geometry_cache_hits = rendered.geometry_hits;
    outcome.geometry_cache_misses = rendered.geometry_misses;
    if (!job.scene.objects.empty() && (compiled || rendered.picture)) {
        outcome.program_cache_hit = !compiled;
    }
    if (rendered.picture) {
        result.picture = std::move(rendered.picture);
    } else if (rendered.stopped) {
        result.stopped = true;
    } else {
        outcome.error = protocol::error_code::render_failed;
        outcome.detail = rendered.error;
    }
}

} // namespace

// What one worker thread shares with the pool and the watchdog. The thread holds it by
// shared_ptr, so a thread the watchdog abandoned still has it after the pool put a new one in
// its place (or was itself destroyed).
struct worker_pool::worker_slot {
    // idle -> running when a job is taken; running -> finishing when its render is over (the
    // worker) or running -> abandoned (the watchdog): a compare-and-swap, so exactly one of
    // the two decides, and an abandoned thread knows it is.
    enum class state : std::uint8_t { idle, running, finishing, abandoned };
    std::atomic<state> phase{state::idle};
    std::atomic<clock::rep> job_started{0}; // clock::time_point::time_since_epoch of the job
    // Written by the thread, read by /readyz and /metrics on the I/O thread.
    std::atomic<bool> ready{false};
    std::atomic<std::uint64_t> geometry_bytes{0};

    std::mutex job_mutex; // guards job
    // The running job, for the watchdog to fail if the render hangs.
    std::shared_ptr<render_job> job;

    // The worker's side of the running -> finishing decision; false: abandoned.
    bool finish_running() {
        auto expected = state::running;
        return phase.compare_exchange_strong(expected, state::finishing);
    }
};

worker_pool::worker_pool(job_queue& queue, unsigned count, worker_options options,
                         metrics_registry& metrics)
    : queue_(queue), count_(count), options_(std::move(options)), metrics_(metrics),
      faults_(options_.faults) {}

worker_pool::~worker_pool() {
    join();
}

unsigned worker_pool::start() {
    {
        const std::lock_guard lock(mutex_);
        slots_.reserve(count_);
        threads_.reserve(count_);
        for (unsigned i = 0; i < count_; ++i) {
            slots_.push_back(std::make_shared<worker_slot>());
            threads_.emplace_back([this, i, slot = slots_.back()] { run(i, slot, true); });
            ++live_threads_;
        }
    }
    std::unique_lock lock(mutex_);
    started_changed_.wait(lock, [this] { return started_ == count_; });
    watchdog_ = std::thread([this] { watch(); });
    return count_ - static_cast<unsigned>(start_errors_.size());
}

void worker_pool::join() {
    {
        // The watchdog runs until the workers have ended: a worker that hangs while the pool
        // drains is still replaced, and its replacement finds the queue closed and ends.
        std::unique_lock lock(mutex_);
        threads_changed_.wait(lock, [this] { return live_threads_ == 0; });
        stopping_ = true;
    }
    threads_changed_.notify_all();
    if (watchdog_.joinable()) {
        watchdog_.join();
    }
    const std::lock_guard lock(mutex_);
    for (auto& thread : threads_) {
        if (thread.joinable()) {
            thread.join();
        }
    }
}

unsigned worker_pool::ready_count() const {
    const std::lock_guard lock(mutex_);
    return static_cast<unsigned>(std::count_if(
        slots_.begin(), slots_.end(), [](const auto& slot) { return slot->ready.load(); }));
}

std::uint64_t worker_pool::geometry_cache_bytes() const {
    const std::lock_guard lock(mutex_);
    std::uint64_t bytes = 0;
    for (const auto& slot : slots_) {
        bytes += slot->geometry_bytes.load();
    }
    return bytes;
}

renderer::backend_info worker_pool::backend() const {
    const std::lock_guard lock(mutex_);
    return backend_.value_or(renderer::backend_info{});
}

std::vector<std::string> worker_pool::start_errors() const {
    const std::lock_guard lock(mutex_);
    return start_errors_;
}

std::string worker_pool::run_canary(renderer::scene_renderer& scene_renderer,
                                    fault_injector::worker_faults& faults) {
    std::string why;
    try {
        auto rendered = scene_renderer.render(canary_scene());
        why = rendered.picture ? check_canary(*rendered.picture) : "render: " + rendered.error;
    } catch (...) {
        why = current_exception_text();
    }
    // Only canaries after start-up are failed on purpose, so that a daemon under test still
    // starts (a worker failing its first canary is a start error).
    bool after_start = false;
    {
        const std::lock_guard lock(mutex_);
        after_start = started_ == count_;
    }
    if (why.empty() && after_start && faults.should(fault_point::canary)) {
        why = "failed on purpose (--inject-canary-failures)";
    }
    metrics_.count_canary(why.empty());
    return why;
}

void worker_pool::deliver(render_job& job, job_outcome outcome, bool fail_completion) {
    const double queue_ms = outcome.queue_ms;
    metrics_.count_finished(outcome.counted());
    faults_.delay_completion();
    try {
        if (fail_completion) {
            throw std::runtime_error("the completion failed on purpose "
                                     "(--inject-complete-fault-every)");
        }
        job.complete(std::move(outcome));
        return;
    } catch (...) {
        metrics_.count_worker_fault(metrics_registry::fault_stage::complete);
        // The ticket is decided, so nobody else will answer: the job still needs one.
        try {
            job.complete(
                failed_outcome(queue_ms, "completing the job: " + current_exception_text()));
        } catch (...) {
            log_event(log_level::error, "completion_failed",
                      "halfwayd: a job's completion failed twice; its client gets no answer "
                      "before its deadline");
        }
    }
}

void worker_pool::give_up_on(unsigned index, const std::shared_ptr<worker_slot>& slot,
                             double ran_ms) {
    const std::string what =
        "worker " + std::to_string(index) + ": a render has run " +
        std::to_string(static_cast<long long>(ran_ms)) +
        " ms, past --render-timeout-ms=" + std::to_string(options_.render_timeout.count());
    if (options_.abort_on_hang) {
        log_event(log_level::error, "render_hung",
                  "halfwayd: " + what + ": exiting (--abort-on-hang)",
                  {{"worker", std::int64_t{index}}, {"ran_ms", ran_ms}});
        std::_Exit(exit_render_hung);
    }
    log_event(log_level::error, "render_hung",
              "halfwayd: " + what + ": worker marked not ready and replaced",
              {{"worker", std::int64_t{index}}, {"ran_ms", ran_ms}});
    slot->ready.store(false);
    slot->geometry_bytes.store(0);
    --busy_;
    metrics_.count_worker_hung();
    std::shared_ptr<render_job> job;
    {
        const std::lock_guard lock(slot->job_mutex);
        job = slot->job;
    }
    if (job && job->ticket->try_finish(job_phase::failed)) {
        deliver(*job,
                failed_outcome(milliseconds_since(job->enqueued) - ran_ms,
                               "the render ran past the render timeout of " +
                                   std::to_string(options_.render_timeout.count()) +
                                   " ms; its worker was replaced"),
                false);
    }
    const std::lock_guard lock(mutex_);
    threads_[index].detach();
    auto replacement = std::make_shared<worker_slot>();
    slots_[index] = replacement;
    threads_[index] = std::thread([this, index, replacement] { run(index, replacement, false); });
    // The abandoned thread no longer counts; its replacement does.
}

void worker_pool::watch() {
    const auto period = std::clamp(options_.render_timeout / 8, std::chrono::milliseconds(1),
                                   std::chrono::milliseconds(100));
    std::unique_lock lock(mutex_);
    while (!threads_changed_.wait_for(lock, period, [this] { return stopping_; })) {
        const auto now = clock::now();
        for (unsigned i = 0; i < slots_.size(); ++i) {
            const auto slot = slots_[i];
            if (slot->phase.load() != worker_slot::state::running) {
                continue;
            }
            const clock::time_point started{clock::duration{slot->job_started.load()}};
            const auto ran = now - started;
            if (ran <= options_.render_timeout) {
                continue;
            }
            auto expected = worker_slot::state::running;
            if (!slot->phase.compare_exchange_strong(expected, worker_slot::state::abandoned)) {
                continue; // it finished just now
            }
            lock.unlock();
            give_up_on(i, slot, std::chrono::duration<double, std::milli>(ran).count());
            lock.lock();
        }
    }
}

// One worker thread's own state, in the thread's frame (run): its renderer, created, used and
// destroyed on this thread only; its count of jobs for the faults; its next canary. What it
// shares with the pool and the watchdog is in `slot_`. Once the watchdog has abandoned the
// thread (slot_->phase), it touches nothing but itself and `slot_`: the pool may be gone.
class worker_pool::worker_thread {
public:
    worker_thread(worker_pool& pool, unsigned index, std::shared_ptr<worker_slot> slot)
        : pool_(pool), index_(index), slot_(std::move(slot)), faults_(pool.faults_.for_worker()) {}

    // Destroys the renderer this thread has (and its context) and makes a new one, proven by
    // the canary; returns why not, and leaves no renderer then.
    std::string make_renderer();
    // make_renderer, counted as a restart.
    std::string replace_renderer();
    // The canary is due one interval from now.
    void schedule_canary() { next_canary_ = clock::now() + pool_.options_.canary_interval; }
    clock::time_point next_canary() const { return next_canary_; }
    // When it is due (also while jobs wait: a worker that is never idle must still prove
    // itself; it costs about a millisecond on llvmpipe), the canary, and a renderer that
    // fails it, or none, made anew.
    void canary_if_due();
    // One job from the queue to its answer. False: the watchdog gave up on its render, and
    // this thread must end without touching the pool.
    bool handle(render_job&& taken);
    // The thread ends: its renderer goes, and its slot is neither ready nor holding geometry.
    void close();

private:
    bool claim(render_job& job, double queue_ms);
    void begin_watch(const std::shared_ptr<render_job>& job);
    rendered_job render_watched(render_job& job, double queue_ms);
    void render(renderer::scene_renderer& scene_renderer, render_job& job, rendered_job& result);
    bool end_watch();
    void after_render(const render_job& job, rendered_job& result);
    void encode(const render_job& job, rendered_job& result);
    void release(const rendered_job& result, busy_mark& busy);
    void answer(render_job& job, rendered_job& result);
    void fail(const std::shared_ptr<render_job>& job, busy_mark& busy);

    worker_pool& pool_;
    const unsigned index_;
    const std::shared_ptr<worker_slot> slot_;
    fault_injector::worker_faults faults_;
    std::optional<renderer::scene_renderer> renderer_;
    clock::time_point next_canary_;
};

std::string worker_pool::worker_thread::make_renderer() {
    slot_->ready.store(false);
    renderer_.reset();
    try {
        renderer_.emplace(renderer::gl_context::create(pool_.options_.context),
                          pool_.options_.geometry_cache_bytes);
    } catch (...) {
        renderer_.reset();
        return current_exception_text();
    }
    {
        const std::lock_guard lock(pool_.mutex_);
        if (!pool_.backend_) {
            pool_.backend_ = renderer_->info();
        }
    }
    if (auto why = pool_.run_canary(*renderer_, faults_); !why.empty()) {
        renderer_.reset();
        return "canary: " + why;
    }
    slot_->ready.store(true);
    return {};
}

std::string worker_pool::worker_thread::replace_renderer() {
    pool_.metrics_.count_worker_restart();
    return make_renderer();
}

void worker_pool::worker_thread::canary_if_due() {
    if (clock::now() < next_canary_) {
        return;
    }
    if (!renderer_ || !pool_.run_canary(*renderer_, faults_).empty()) {
        (void)replace_renderer();
    }
    schedule_canary();
}

bool worker_pool::worker_thread::handle(render_job&& taken) {
    std::shared_ptr<render_job> job;
    busy_mark busy;
    try {
        // Shared with the slot, so that the watchdog can fail it if the render hangs.
        job = std::make_shared<render_job>(std::move(taken));
        const double queue_ms = milliseconds_since(job->enqueued);
        if (!claim(*job, queue_ms)) {
            return true;
        }
        busy.take(pool_.busy_);
        begin_watch(job);
        rendered_job result = render_watched(*job, queue_ms);
        if (!end_watch()) {
            busy.abandon();
            return false;
        }
        after_render(*job, result);
        release(result, busy);
        answer(*job, result);
    } catch (...) {
        // Only outside the watched part, which catches everything itself: an allocation
        // failed while an answer was being made. The job fails, the thread goes on.
        fail(job, busy);
    }
    return true;
}

// The checks before a job's render. One past its deadline is answered 504 here; one that
// ended while it waited is skipped (whoever ended it has answered). True: the job is this
// worker's to render, and counted as its next.
bool worker_pool::worker_thread::claim(render_job& job, double queue_ms) {
    if (clock::now() >= job.ticket->deadline()) {
        if (job.ticket->try_finish(job_phase::deadline_exceeded)) {
            pool_.metrics_.observe_queue_wait(queue_ms);
            pool_.deliver(job, deadline_outcome(job, queue_ms, "the job waited in the queue"),
                          false);
        }
        return false;
    }
    if (!job.ticket->try_start()) {
        return false;
    }
    pool_.metrics_.observe_queue_wait(queue_ms);
    faults_.count_job();
    return true;
}

// The job becomes the slot's running one: from here to end_watch() the watchdog may give up
// on this thread.
void worker_pool::worker_thread::begin_watch(const std::shared_ptr<render_job>& job) {
    {
        const std::lock_guard lock(slot_->job_mutex);
        slot_->job = job;
    }
    slot_->job_started.store(clock::now().time_since_epoch().count());
    slot_->phase.store(worker_slot::state::running);
}

// The watched part: the job's render, on a renderer made anew if the last job left it
// unusable. Nothing in it may throw past it.
rendered_job worker_pool::worker_thread::render_watched(render_job& job, double queue_ms) {
    rendered_job result;
    result.queue_ms = queue_ms;
    result.outcome.queue_ms = queue_ms;
    if (faults_.should(fault_point::hang)) {
        // A render that never comes back and hears nothing: only the watchdog ends it.
        fault_injector::hang_for_ever();
    }
    try {
        if (!renderer_ || !renderer_->usable()) {
            (void)replace_renderer();
        }
        if (!renderer_) {
            result.outcome.error = protocol::error_code::render_failed;
            result.outcome.detail = "no working OpenGL context on this worker";
        } else {
            render(*renderer_, job, result);
        }
    } catch (...) {
        // render() reports failures as values; this is bad_alloc and the like. The renderer's
        // state is unknown, so it is replaced (after the watch).
        result.render_fault = true;
        result.stopped = false;
        result.picture.reset();
        renderer_.reset();
        try {
            result.outcome = failed_outcome(queue_ms, "rendering: " + current_exception_text());
        } catch (...) {
            result.outcome.error = protocol::error_code::render_failed;
        }
    }
    return result;
}

// The render with its prediction. "auto" slices and stacks become the values the predictor
// chose, reported with the answer (the Halfway-Tessellation header, the job's status), both
// from one measurement of each object's error model, before the draw that needs the choice.
// Without "auto" the prediction (Halfway-Error) runs while the frame rasterises instead.
void worker_pool::worker_thread::render(renderer::scene_renderer& scene_renderer, render_job& job,
                                        rendered_job& result) {
    job_outcome& outcome = result.outcome;
    bool predicted = false;
    const auto predict_while_drawing = [&] {
        outcome.shading_error = renderer::describe(renderer::predict_shading_error(job.scene));
        predicted = true;
    };
    if (renderer::has_auto_tessellation(job.scene)) {
        const auto resolved = renderer::resolve_auto_tessellation_and_predict(job.scene);
        outcome.tessellation = renderer::describe(resolved.choices);
        outcome.shading_error = renderer::describe(resolved.predicted);
        predicted = true;
    }
    // The renderer looks up one program per render that has objects, compiling it on a miss,
    // so a grown cache means a miss (for /metrics; the cache is this thread's own, so no other
    // thread can change the count meanwhile).
    const std::size_t programs_before = scene_renderer.cached_program_count();
    auto render_options = render_options_for(job, pool_.options_.draw_batch_triangles);
    if (!predicted) {
        render_options.while_drawing = predict_while_drawing;
    }
    auto rendered = scene_renderer.render(job.scene, render_options);
    if (!predicted && !rendered.stopped) {
        predict_while_drawing(); // the render failed before its draws
    }
    if (faults_.should(fault_point::alloc)) {
        throw std::bad_alloc();
    }
    const bool compiled = scene_renderer.cached_program_count() > programs_before;
    take_render_result(job, std::move(rendered), compiled, result);
}

// The render is over: the worker's side of the running -> finishing decision, then the slot
// holds no job. False: the watchdog decided first, gave up on this render and answered its
// job; a new thread has this worker's place.
bool worker_pool::worker_thread::end_watch() {
    if (!slot_->finish_running()) {
        return false;
    }
    const std::lock_guard lock(slot_->job_mutex);
    slot_->job.reset();
    return true;
}

// After the watch: an injected context loss, a stopped render counted, a renderer that the
// job left unusable replaced now rather than when the next job comes (so /readyz tells the
// truth meanwhile), and the picture encoded.
void worker_pool::worker_thread::after_render(const render_job& job, rendered_job& result) {
    try {
        if (faults_.should(fault_point::context_loss)) {
            result.picture.reset();
            result.outcome.error = protocol::error_code::render_failed;
            result.outcome.detail = "the OpenGL context was lost (--inject-context-loss-every)";
            renderer_.reset();
        }
        if (result.stopped) {
            pool_.metrics_.count_render_stopped();
        }
        if (!renderer_ || !renderer_->usable()) {
            (void)replace_renderer();
        }
        if (result.picture) {
            encode(job, result);
        }
    } catch (...) {
        // Replacing the renderer threw (it catches its own errors, so this is bad_alloc and
        // the like): fail the job rather than the thread.
        result.outcome =
            failed_outcome(result.queue_ms, "after rendering: " + current_exception_text());
        renderer_.reset();
    }
}

// The picture encoded: CPU only, the pixels are in host memory, the context is not involved.
// An exception fails the job alone.
void worker_pool::worker_thread::encode(const render_job& job, rendered_job& result) {
    job_outcome& outcome = result.outcome;
    try {
        const auto encode_start = clock::now();
        if (faults_.should(fault_point::encode)) {
            throw std::runtime_error("the encoder failed on purpose "
                                     "(--inject-encode-fault-every)");
        }
        auto encoded = renderer::encode(*result.picture, job.format, job.scene.output,
                                        job.scene.image.background);
        outcome.encode_ms = milliseconds_since(encode_start);
        if (encoded.error.empty()) {
            outcome.bytes = std::move(encoded.bytes);
        } else {
            outcome.error = protocol::error_code::render_failed;
            outcome.detail = encoded.error;
        }
    } catch (...) {
        pool_.metrics_.count_worker_fault(metrics_registry::fault_stage::encode);
        outcome = failed_outcome(result.queue_ms, "encoding: " + current_exception_text());
    }
}

// The worker is done with the job: a render fault counted, the slot idle with this renderer's
// geometry, the busy count given back; then comes the answer.
void worker_pool::worker_thread::release(const rendered_job& result, busy_mark& busy) {
    if (result.render_fault) {
        pool_.metrics_.count_worker_fault(metrics_registry::fault_stage::render);
    }
    slot_->geometry_bytes.store(renderer_ ? renderer_->geometry_cache_bytes() : 0);
    slot_->phase.store(worker_slot::state::idle);
    busy.give_back();
}

// The job's end, if its ticket is still this worker's to decide: a render stopped at its
// deadline answers 504 (one stopped because someone else ended the ticket: nothing to do); a
// result after the deadline, 504 too; else done or failed. A ticket ended meanwhile (the job
// cancelled or timed out) discards the result.
void worker_pool::worker_thread::answer(render_job& job, rendered_job& result) {
    const bool late = clock::now() > job.ticket->deadline();
    if (result.stopped) {
        if (job.ticket->try_finish(job_phase::deadline_exceeded)) {
            pool_.deliver(job, deadline_outcome(job, result.queue_ms, "the render was stopped"),
                          false);
        }
        return;
    }
    if (late) {
        result.outcome = deadline_outcome(job, result.queue_ms, "the render ended");
    }
    const job_phase final_phase = !result.outcome.error ? job_phase::done
                                  : late                ? job_phase::deadline_exceeded
                                                        : job_phase::failed;
    if (job.ticket->try_finish(final_phase)) {
        pool_.deliver(job, std::move(result.outcome), faults_.should(fault_point::complete));
    }
}

// An exception outside the watched part: the slot idle, the busy count given back, the job
// (if it was made) failed once through its ticket. Called while the exception is handled.
void worker_pool::worker_thread::fail(const std::shared_ptr<render_job>& job, busy_mark& busy) {
    if (slot_->phase.load() == worker_slot::state::finishing) {
        slot_->phase.store(worker_slot::state::idle);
    }
    busy.give_back();
    try {
        {
            const std::lock_guard lock(slot_->job_mutex);
            slot_->job.reset();
        }
        if (job && job->ticket->try_finish(job_phase::failed)) {
            pool_.deliver(*job, failed_outcome(0, "handling the job: " + current_exception_text()),
                          false);
        }
    } catch (...) {
        log_event(log_level::error, "job_failed_twice",
                  "halfwayd: worker " + std::to_string(index_) + ": a job failed twice over",
                  {{"worker", std::int64_t{index_}}});
    }
}

void worker_pool::worker_thread::close() {
    renderer_.reset();
    slot_->geometry_bytes.store(0);
    slot_->ready.store(false);
}

void worker_pool::report_first_renderer(unsigned index, bool initial, const std::string& error) {
    if (initial) {
        {
            const std::lock_guard lock(mutex_);
            if (!error.empty()) {
                start_errors_.push_back("worker " + std::to_string(index) + ": " + error);
            }
            ++started_;
        }
        started_changed_.notify_all();
    } else if (!error.empty()) {
        log_event(log_level::error, "no_context",
                  "halfwayd: worker " + std::to_string(index) +
                      ": its replacement has no context yet: " + error,
                  {{"worker", std::int64_t{index}}, {"error", error}});
    }
}

void worker_pool::end_thread() {
    {
        const std::lock_guard lock(mutex_);
        --live_threads_;
    }
    threads_changed_.notify_all();
}

// The body of one worker thread: a renderer proven by the canary, then the queue's jobs, the
// canary again whenever it is due, until the queue is closed and drained.
void worker_pool::run(unsigned index, std::shared_ptr<worker_slot> slot, bool initial) {
    worker_thread worker(*this, index, std::move(slot));
    report_first_renderer(index, initial, worker.make_renderer());
    lower_this_threads_priority(index, options_.nice_increment);
    worker.schedule_canary();
    while (true) {
        worker.canary_if_due();
        auto next = queue_.pop(worker.next_canary());
        if (next.closed) {
            break;
        }
        if (next.job && !worker.handle(std::move(*next.job))) {
            return; // abandoned by the watchdog: the pool may be gone
        }
    }
    worker.close();
    end_thread();
}

} // namespace halfway::server
