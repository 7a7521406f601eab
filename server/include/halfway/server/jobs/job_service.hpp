#pragma once

#include <halfway/protocol/scene.hpp>
#include <halfway/server/http/net.hpp>
#include <halfway/server/jobs/job_store.hpp>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

namespace halfway::server {

// What POST /v1/jobs hands the job service: a scene the request path accepted.
struct job_submission {
    protocol::scene scene;
    // The request body the scene was parsed from: what a shared store hands to the replica that
    // renders it. Valid until the submission's answer has been given.
    std::string_view scene_text;
    renderer::image_format format = renderer::image_format::png;
    std::string etag;
    std::chrono::milliseconds deadline{0};
    double cost_ms = 0;
    std::uint64_t bytes = 0;
};

// Why a job request could not be served: the answer the endpoint gives instead.
struct job_refusal {
    enum class kind {
        queue_full,  // 503 queue_full, Retry-After (the queue or the shared stream is full)
        draining,    // 503 queue_full, Retry-After (the daemon is shutting down)
        unavailable, // 503 job_store_unavailable, Retry-After (the shared store cannot be reached)
    };
    kind why = kind::unavailable;
    std::string detail;
};

struct submit_answer {
    std::optional<std::string> id; // queued; else `refusal`
    job_refusal refusal;
};
struct find_answer {
    std::optional<job_store::job_view> job; // nullopt and no refusal: 404
    std::optional<job_refusal> refusal;
};
struct remove_answer {
    job_store::delete_result result = job_store::delete_result::not_found;
    std::optional<job_refusal> refusal;
};

// The one concept behind /v1/jobs: where jobs wait, who renders them and where their results
// are kept. Two implementations: the in-process store (local_job_service: job_store and this
// daemon's queue, the default) and the shared one (redis_job_service: a Redis stream that
// every replica's workers consume, records and results in Redis).
//
// Every request member answers through `done`, once, on `executor` (the session's strand): at
// once, from inside the call, when no round trip is needed, else later. None ever blocks the
// caller on the network.
class job_service {
public:
    virtual ~job_service() = default;

    virtual void submit(job_submission job, net::any_io_executor executor,
                        std::function<void(submit_answer)> done) = 0;
    // `with_image`: the image's bytes are wanted (GET/HEAD .../image), not only the status.
    virtual void find(std::string id, bool with_image, net::any_io_executor executor,
                      std::function<void(find_answer)> done) = 0;
    virtual void remove(std::string id, net::any_io_executor executor,
                        std::function<void(remove_answer)> done) = 0;

    // After the workers started: a shared store begins to take jobs from the stream.
    virtual void start() {}
    // Before the parse pool and the workers go: no more round trips, threads joined.
    virtual void stop() {}
    // SIGTERM: this replica's jobs that no worker has taken yet and nobody else could render
    // are cancelled (the in-process store's queued jobs); returns how many. A shared store
    // cancels none: its queued jobs wait in the stream for the other replicas.
    virtual std::size_t cancel_queued() = 0;

    // /readyz: why job requests cannot be served now, or nullopt.
    virtual std::optional<std::string> unavailable_reason() const = 0;
    // /readyz and /v1/info: {"kind": "memory"|"redis", ...}.
    virtual nlohmann::json describe() const = 0;
    // /metrics: bytes charged by ended jobs, and records live and ended.
    virtual std::uint64_t stored_bytes() = 0;
    virtual std::size_t stored_jobs() = 0;

    // Meshes of POST /v1/meshes shared with the other replicas (mesh_library.hpp), as their
    // canonical JSON under their id. Unlike the members above these block on their round trip
    // (the mesh library runs on the parse pool), and a store that cannot be reached is
    // absence, not an error: the mesh stays on this replica only. The in-process store shares
    // nothing.
    virtual void share_mesh(std::string_view /*id*/, std::string_view /*mesh_json*/) {}
    virtual std::optional<std::string> shared_mesh(std::string_view /*id*/) { return std::nullopt; }
    // Whether the shared store held it.
    virtual bool unshare_mesh(std::string_view /*id*/) { return false; }
};

} // namespace halfway::server
