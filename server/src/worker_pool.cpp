#include <halfway/renderer/scene_renderer.hpp>
#include <halfway/server/worker_pool.hpp>

#include <chrono>
#include <exception>

namespace halfway::server {

namespace {

double milliseconds_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
        .count();
}

} // namespace

worker_pool::worker_pool(job_queue& queue, unsigned count, renderer::context_options options)
    : queue_(queue), count_(count), options_(std::move(options)),
      ready_(std::make_unique<std::atomic<bool>[]>(count)) {}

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

renderer::backend_info worker_pool::backend() const {
    const std::lock_guard lock(mutex_);
    return backend_.value_or(renderer::backend_info{});
}

std::vector<std::string> worker_pool::start_errors() const {
    const std::lock_guard lock(mutex_);
    return start_errors_;
}

// The body of one worker thread. The renderer lives in this frame: created, used and destroyed
// on this thread only.
void worker_pool::run(unsigned index) {
    std::optional<renderer::scene_renderer> scene_renderer;
    // Makes sure this thread holds a usable renderer; returns why not otherwise.
    const auto ensure_renderer = [&]() -> std::string {
        if (scene_renderer && scene_renderer->usable()) {
            return {};
        }
        // Destroy the old one (and its context) before making the next, on this thread.
        scene_renderer.reset();
        ready_[index].store(false);
        try {
            scene_renderer.emplace(renderer::gl_context::create(options_));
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
        ready_[index].store(true);
        return {};
    };

    {
        const std::string error = ensure_renderer();
        const std::lock_guard lock(mutex_);
        if (!error.empty()) {
            start_errors_.push_back("worker " + std::to_string(index) + ": " + error);
        }
        ++started_;
    }
    started_changed_.notify_all();

    while (auto job = queue_.pop()) {
        ++busy_;
        job_outcome outcome;
        outcome.queue_ms = milliseconds_since(job->enqueued);
        if (const std::string why = ensure_renderer(); !why.empty()) {
            outcome.error = protocol::error_code::render_failed;
            outcome.detail = "no OpenGL context: " + why;
        } else {
            std::optional<renderer::image> picture;
            try {
                // The renderer looks up one program per render that has objects, compiling it
                // on a miss, so a grown cache means a miss (for /metrics; the cache is this
                // thread's own, so no other thread can change the count meanwhile).
                const std::size_t programs_before = scene_renderer->cached_program_count();
                auto rendered = scene_renderer->render(
                    job->scene, {.float_samples = renderer::wants_float_samples(job->format)});
                outcome.render_ms = rendered.timings.render_ms + rendered.timings.readback_ms;
                const bool compiled = scene_renderer->cached_program_count() > programs_before;
                if (!job->scene.objects.empty() && (compiled || rendered.picture)) {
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
            // Replace a renderer that the job left unusable now, not when the next job comes,
            // so /readyz tells the truth meanwhile.
            if (!scene_renderer || !scene_renderer->usable()) {
                (void)ensure_renderer();
            }
            if (picture) {
                // CPU only: the pixels are in host memory, the context is not involved.
                const auto encode_start = std::chrono::steady_clock::now();
                auto encoded =
                    renderer::encode(*picture, job->format, job->scene.output.compression);
                outcome.encode_ms = milliseconds_since(encode_start);
                if (encoded.error.empty()) {
                    outcome.bytes = std::move(encoded.bytes);
                } else {
                    outcome.error = protocol::error_code::render_failed;
                    outcome.detail = encoded.error;
                }
            }
        }
        --busy_;
        job->complete(std::move(outcome));
    }
    scene_renderer.reset();
    ready_[index].store(false);
}

} // namespace halfway::server
