#pragma once

#include <halfway/protocol/error_code.hpp>
#include <halfway/protocol/scene.hpp>
#include <halfway/renderer/encoding/encode.hpp>
#include <halfway/server/jobs/job_ticket.hpp>
#include <halfway/server/ops/metrics.hpp>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace halfway::server {

// What a worker hands back for one job. Nothing is thrown across the worker thread boundary:
// a failure is `error` with a sentence in `detail`.
struct job_outcome {
    std::vector<unsigned char> bytes; // the encoded image, on success
    std::optional<protocol::error_code> error;
    std::string detail;
    double queue_ms = 0;
    double render_ms = 0; // render and read-back
    double encode_ms = 0;
    // Whether the render found its shader program compiled (true) or compiled it (false);
    // empty when no program was looked up (no objects, or the render failed before).
    std::optional<bool> program_cache_hit;
    // Objects whose geometry the worker's renderer had uploaded already, or had to build.
    std::uint32_t geometry_cache_hits = 0;
    std::uint32_t geometry_cache_misses = 0;
    // What "auto" tessellation chose (renderer::describe); empty when the scene has none.
    std::string tessellation;
    // The Halfway-Error of the frame: the predicted shading error, or "unknown".
    std::string shading_error;

    // What the counters of /metrics take from it.
    finished_job counted() const {
        return {.end = error == protocol::error_code::deadline_exceeded
                           ? finished_job::ending::deadline_exceeded
                       : error ? finished_job::ending::failed
                               : finished_job::ending::done,
                .render_ms = render_ms,
                .encode_ms = encode_ms,
                .program_cache_hit = program_cache_hit,
                .geometry_cache_hits = geometry_cache_hits,
                .geometry_cache_misses = geometry_cache_misses};
    }
};

// One validated scene waiting for a worker. Validation happened on the I/O thread before the
// job was made, so a worker only ever sees scenes that parse.
struct render_job {
    protocol::scene scene;
    renderer::image_format format = renderer::image_format::png;
    std::chrono::steady_clock::time_point enqueued;
    // What the job charges the queue while it waits (job_queue): its predicted render time
    // (renderer::estimate_render_ms) and the request bytes it was parsed from.
    double cost_ms = 0;
    std::uint64_t bytes = 0;
    // Shared with whoever waits for the job (a session, the job store): how it ends is decided
    // there (job_ticket.hpp). Never null.
    std::shared_ptr<job_ticket> ticket;
    // Called once, on the worker thread (or the watchdog's, for a hung render), and only when
    // the worker pool decided the job's end (done, failed, or deadline_exceeded found by the
    // worker). It must not block and must not touch a session directly: it posts the outcome
    // onto the session's strand. If it throws, it is called once more with a render_failed
    // outcome, so that the job still gets an answer: a second call after a throw must be
    // harmless (the session ignores an outcome for a request it answered, the job store one
    // for a job that ended).
    std::function<void(job_outcome)> complete;
};

} // namespace halfway::server
