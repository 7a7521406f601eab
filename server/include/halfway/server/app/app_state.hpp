#pragma once

#include <halfway/protocol/mesh_cache.hpp>
#include <halfway/renderer/prediction/render_cost.hpp>
#include <halfway/server/app/server_config.hpp>
#include <halfway/server/http/net.hpp>
#include <halfway/server/jobs/in_flight_token.hpp>
#include <halfway/server/jobs/job_queue.hpp>
#include <halfway/server/jobs/job_service.hpp>
#include <halfway/server/jobs/render_flights.hpp>
#include <halfway/server/jobs/result_cache.hpp>
#include <halfway/server/jobs/scene_pricing.hpp>
#include <halfway/server/jobs/worker_pool.hpp>
#include <halfway/server/meshes/mesh_library.hpp>
#include <halfway/server/ops/metrics.hpp>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <utility>

namespace halfway::server {

// What every session shares: configuration, the queue, the workers and the shutdown state.
// Sessions hold it by shared_ptr, so it outlives the last of them.
//
// Threading: config is read-only after construction; queue, workers and metrics are
// thread-safe;
// the atomics are written by the I/O thread and read anywhere.
class app_state {
public:
    explicit app_state(server_config configuration);
    ~app_state();
    app_state(const app_state&) = delete;
    app_state& operator=(const app_state&) = delete;

    // In this order: the workers (last) are joined first on destruction, and they use every
    // member above them.
    const server_config config;
    // /metrics; thread-safe (metrics.hpp).
    metrics_registry metrics;
    // This replica's name (--instance, else HOST-PID): logs, metrics, job records.
    const std::string instance;
    // The jobs of /v1/jobs, in this process or shared through Redis (job_service.hpp);
    // thread-safe. Made last in the constructor: a shared store uses the members below.
    std::unique_ptr<job_service> jobs;
    // Finished /v1/render images by ETag; thread-safe (result_cache.hpp).
    result_cache results;
    // Parsed explicit meshes by their text (protocol/mesh_cache.hpp); thread-safe.
    protocol::mesh_cache meshes;
    // Meshes uploaded by POST /v1/meshes, which scenes name by reference (mesh_library.hpp);
    // thread-safe.
    mesh_library uploaded_meshes;
    // Identical /v1/render scenes in flight at once, rendered once; thread-safe.
    render_flights flights;
    // What admission predicts a scene costs (renderer/prediction/render_cost.hpp): the fitted
    // defaults.
    const renderer::render_cost_model cost_model;
    job_queue queue;
    worker_pool workers;
    // Each thread waits for one importer process of a model body (config.import_concurrency),
    // so that the I/O thread and the parsers never do.
    net::thread_pool importers;
    // Parses, validates and hashes request bodies off the I/O thread (config.parse_threads).
    // Last, so destroyed first: its threads are joined while everything they use still lives.
    net::thread_pool parsers;
    // Bodies handed to the parsers and not yet parsed (bounded by the transport's budgets).
    std::atomic<std::size_t> parses_pending{0};

    // Set on the first SIGTERM / SIGINT: /readyz answers 503, answers carry Connection: close.
    std::atomic<bool> draining{false};
    // Jobs queued or running: /v1/render requests whose answer is not written yet, and
    // /v1/jobs jobs not yet ended. The drain waits for 0.
    std::atomic<std::size_t> renders_in_flight{0};

    // What a scene's text is parsed and priced with (scene_pricing.hpp).
    scene_sources scenes() {
        return {.limits = config.limits,
                .meshes = meshes,
                .references = uploaded_meshes,
                .cost_model = cost_model};
    }

    // A fresh request id: a per-process random prefix and a counter.
    std::string next_request_id();
    // /readyz: every worker holds a usable context, the queue has room, no drain has begun,
    // the job store can be reached.
    bool ready() const;

private:
    std::string id_prefix_;
    std::atomic<std::uint64_t> id_counter_{0};
};

} // namespace halfway::server
