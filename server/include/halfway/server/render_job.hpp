#pragma once

#include <halfway/protocol/error_code.hpp>
#include <halfway/protocol/scene.hpp>
#include <halfway/renderer/encode.hpp>

#include <chrono>
#include <functional>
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
};

// One validated scene waiting for a worker. Validation happened on the I/O thread before the
// job was made, so a worker only ever sees scenes that parse.
struct render_job {
    protocol::scene scene;
    renderer::image_format format = renderer::image_format::png;
    std::chrono::steady_clock::time_point enqueued;
    // Called exactly once, on the worker thread that ran the job. It must not block and must
    // not touch the session directly: it posts the outcome onto the session's strand.
    std::function<void(job_outcome)> complete;
};

} // namespace halfway::server
