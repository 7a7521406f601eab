#include <halfway/renderer/auto_tessellation.hpp>
#include <halfway/server/canary.hpp>
#include <halfway/server/worker_pool.hpp>

#include <chrono>
#include <exception>

namespace halfway::server {

namespace {

using clock = std::chrono::steady_clock;

double milliseconds_since(clock::time_point start) {
    return std::chrono::duration<double, std::milli>(clock::now() - start).count();
}

job_outcome deadline_outcome(const render_job& job, double queue_ms, bool rendered) {
    job_outcome outcome;
    outcome.queue_ms = queue_ms;
    outcome.error = protocol::error_code::deadline_exceeded;
    const auto budget = std::chrono::duration_cast<std::chrono::milliseconds>(
        job.ticket->deadline() - job.enqueued);
    outcome.detail = std::string(rendered ? "the render ended" : "the job waited in the queue") +
                     " past its deadline of " + std::to_string(budget.count()) + " ms";
    return outcome;
}

} // namespace

worker_pool::worker_pool(job_queue& queue, unsigned count, worker_options options,
                         metrics_registry& metrics)
    : queue_(queue), count_(count), options_(std::move(options)), metrics_(metrics),
      ready_(std::make_unique<std::atomic<bool>[]>(count)),
      geometry_bytes_(std::make_unique<std::atomic<std::uint64_t>[]>(count)),
      canary_failures_to_inject_(options_.inject_canary_failures) {}

worker_pool::~worker_pool() {
    join();
}

unsigned worker_pool::start() {
    threads_.reserve(count_);
    for (unsigned i = 0; i < count_; ++i) {
        threads_.emplace_back([this, i] { run(i); });
    }
    std::unique_lock lock(mutex_);
    started_changed_.wait(lock, [this] { return started_ == count_; });
    return count_ - static_cast<unsigned>(start_errors_.size());
}

void worker_pool::join() {
    for (auto& thread : threads_) {
        if (thread.joinable()) {
            thread.join();
        }
    }
}

unsigned worker_pool::ready_count() const {
    unsigned ready = 0;
    for (unsigned i = 0; i < count_; ++i) {
        ready += ready_[i].load() ? 1u : 0u;
    }
    return ready;
}

std::uint64_t worker_pool::geometry_cache_bytes() const {
    std::uint64_t bytes = 0;
    for (unsigned i = 0; i < count_; ++i) {
        bytes += geometry_bytes_[i].load();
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

std::string worker_pool::run_canary(renderer::scene_renderer& scene_renderer) {
    std::string why;
    try {
        auto rendered = scene_renderer.render(canary_scene());
        why = rendered.picture ? check_canary(*rendered.picture) : "render: " + rendered.error;
    } catch (const std::exception& error) {
        why = error.what();
    }
    // Only canaries after start-up are failed on purpose, so that a daemon under test still
    // starts (a worker failing its first canary is a start error).
    bool after_start = false;
    {
        const std::lock_guard lock(mutex_);
        after_start = started_ == count_;
    }
    if (why.empty() && after_start) {
        auto remaining = canary_failures_to_inject_.load();
        while (remaining > 0 &&
               !canary_failures_to_inject_.compare_exchange_weak(remaining, remaining - 1)) {
        }
        if (remaining > 0) {
            why = "failed on purpose (--inject-canary-failures)";
        }
    }
    metrics_.count_canary(why.empty());
    return why;
}

// The body of one worker thread. The renderer lives in this frame: created, used and destroyed
// on this thread only.
void worker_pool::run(unsigned index) {
    std::optional<renderer::scene_renderer> scene_renderer;
    // Destroys the renderer this thread has (and its context) and makes a new one, proven by
    // the canary; returns why not, and leaves no renderer then.
    const auto make_renderer = [&]() -> std::string {
        ready_[index].store(false);
        scene_renderer.reset();
        try {
            scene_renderer.emplace(renderer::gl_context::create(options_.context),
                                   options_.geometry_cache_bytes);
        } catch (const std::exception& error) {
            scene_renderer.reset();
            return error.what();
        }
        {
            const std::lock_guard lock(mutex_);
            if (!backend_) {
                backend_ = scene_renderer->info();
            }
        }
        if (auto why = run_canary(*scene_renderer); !why.empty()) {
            scene_renderer.reset();
            return "canary: " + why;
        }
        ready_[index].store(true);
        return {};
    };
    const auto replace_renderer = [&]() -> std::string {
        metrics_.count_worker_restart();
        return make_renderer();
    };

    {
        const std::string error = make_renderer();
        const std::lock_guard lock(mutex_);
        if (!error.empty()) {
            start_errors_.push_back("worker " + std::to_string(index) + ": " + error);
        }
        ++started_;
    }
    started_changed_.notify_all();

    auto next_canary = clock::now() + options_.canary_interval;
    std::uint64_t jobs_run = 0;
    while (true) {
        if (clock::now() >= next_canary) {
            // Also while jobs wait: a worker that is never idle must still prove itself. The
            // canary costs about a millisecond on llvmpipe.
            if (!scene_renderer || !run_canary(*scene_renderer).empty()) {
                (void)replace_renderer();
            }
            next_canary = clock::now() + options_.canary_interval;
        }
        auto next = queue_.pop(next_canary);
        if (next.closed) {
            break;
        }
        if (!next.job) {
            continue;
        }
        render_job& job = *next.job;
        const double queue_ms = milliseconds_since(job.enqueued);
        if (clock::now() >= job.ticket->deadline()) {
            if (job.ticket->try_finish(job_phase::deadline_exceeded)) {
                metrics_.observe_queue_wait(queue_ms);
                auto outcome = deadline_outcome(job, queue_ms, false);
                metrics_.count_finished(outcome);
                job.complete(std::move(outcome));
            }
            continue;
        }
        if (!job.ticket->try_start()) {
            continue; // ended while it waited: whoever ended it has answered
        }
        metrics_.observe_queue_wait(queue_ms);
        ++busy_;
        job_outcome outcome;
        outcome.queue_ms = queue_ms;
        if (!scene_renderer || !scene_renderer->usable()) {
            (void)replace_renderer();
        }
        if (!scene_renderer) {
            outcome.error = protocol::error_code::render_failed;
            outcome.detail = "no working OpenGL context on this worker";
        } else {
            std::optional<renderer::image> picture;
            try {
                // The renderer looks up one program per render that has objects, compiling it
                // on a miss, so a grown cache means a miss (for /metrics; the cache is this
                // thread's own, so no other thread can change the count meanwhile).
                // "auto" slices and stacks become the values the predictor chose, reported
                // with the answer (the Halfway-Tessellation header, the job's status).
                outcome.tessellation =
                    renderer::describe(renderer::resolve_auto_tessellation(job.scene));
                const std::size_t programs_before = scene_renderer->cached_program_count();
                auto rendered = scene_renderer->render(
                    job.scene, {.float_samples = renderer::wants_float_samples(job.format)});
                outcome.render_ms = rendered.timings.render_ms + rendered.timings.readback_ms;
                outcome.geometry_cache_hits = rendered.geometry_hits;
                outcome.geometry_cache_misses = rendered.geometry_misses;
                const bool compiled = scene_renderer->cached_program_count() > programs_before;
                if (!job.scene.objects.empty() && (compiled || rendered.picture)) {
                    outcome.program_cache_hit = !compiled;
                }
                if (rendered.picture) {
                    picture = std::move(rendered.picture);
                } else {
                    outcome.error = protocol::error_code::render_failed;
                    outcome.detail = rendered.error;
                }
            } catch (const std::exception& error) {
                // render() reports failures as values; this is bad_alloc and the like. The
                // renderer's state is unknown, so it is replaced.
                outcome.error = protocol::error_code::render_failed;
                outcome.detail = error.what();
                scene_renderer.reset();
            }
            ++jobs_run;
            if (options_.inject_context_loss_every != 0 &&
                jobs_run % options_.inject_context_loss_every == 0) {
                picture.reset();
                outcome.error = protocol::error_code::render_failed;
                outcome.detail = "the OpenGL context was lost (--inject-context-loss-every)";
                scene_renderer.reset();
            }
            // Replace a renderer that the job left unusable now, not when the next job comes,
            // so /readyz tells the truth meanwhile.
            if (!scene_renderer || !scene_renderer->usable()) {
                (void)replace_renderer();
            }
            if (picture) {
                // CPU only: the pixels are in host memory, the context is not involved.
                const auto encode_start = clock::now();
                auto encoded = renderer::encode(*picture, job.format, job.scene.output.compression);
                outcome.encode_ms = milliseconds_since(encode_start);
                if (encoded.error.empty()) {
                    outcome.bytes = std::move(encoded.bytes);
                } else {
                    outcome.error = protocol::error_code::render_failed;
                    outcome.detail = encoded.error;
                }
            }
        }
        geometry_bytes_[index].store(scene_renderer ? scene_renderer->geometry_cache_bytes() : 0);
        --busy_;
        const bool late = clock::now() > job.ticket->deadline();
        if (late) {
            outcome = deadline_outcome(job, queue_ms, true);
        }
        const job_phase final_phase = !outcome.error ? job_phase::done
                                      : late         ? job_phase::deadline_exceeded
                                                     : job_phase::failed;
        if (job.ticket->try_finish(final_phase)) {
            metrics_.count_finished(outcome);
            job.complete(std::move(outcome));
        }
        // else: cancelled or timed out meanwhile; the result is discarded.
    }
    scene_renderer.reset();
    geometry_bytes_[index].store(0);
    ready_[index].store(false);
}

} // namespace halfway::server
