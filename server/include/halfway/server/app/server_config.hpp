#pragma once

#include <halfway/protocol/limits.hpp>
#include <halfway/server/http/http_session.hpp>
#include <halfway/server/jobs/worker_pool.hpp>
#include <halfway/server/ops/logger.hpp>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace halfway::server {

// Everything halfwayd is configured with at start: each setting is one row of the table in
// settings.hpp (flags, environment, --help; docs/daemon.md).
struct server_config {
    std::string bind = "127.0.0.1";
    std::uint16_t port = 8080; // 0: an ephemeral port, printed on the first stdout line
    unsigned workers = 1;      // render threads, each with its own GL context
    protocol::limits limits;   // queue_capacity and max_body_bytes among them

    // The transport's limits and timeouts (http_session.hpp). Its max_inflight_body_bytes, eight
    // bodies of the default max_body_bytes, keeps memory bounded whatever the number of
    // connections, while scenes of a few KB never meet it. Its max_body_bytes and
    // server_header are no settings: app_state fills them in from limits and the build.
    transport_settings transport;
    // The render workers' device (context.device, --egl-device), canary, watchdog, priority,
    // caches and injected faults (worker_pool.hpp).
    worker_options worker;

    // Admission (docs/daemon.md): a scene predicted to cost more than this many milliseconds of
    // one worker (renderer/prediction/render_cost.hpp) is refused with 422 too_costly.
    double max_render_cost_ms = 2000;
    // The queue's bounds beyond its job count: the predicted work waiting (two workers' full
    // default deadline: work past it would miss its deadline anyway) and the request bytes of
    // the scenes waiting.
    double max_queued_cost_ms = 60'000;
    std::uint64_t max_queued_bytes = 256ull << 20;
    // Threads that parse, validate and hash request bodies, off the I/O thread.
    unsigned parse_threads = 2;
    // Model bodies of POST /v1/meshes (docs/import.md, "As a mesh upload"): each is read by the
    // importer program in a process of its own (model_import_process.hpp), at most
    // import_concurrency at once, under these bounds. An empty importer: none is found, and
    // model bodies are 415 (halfwayd fills in default_importer_path()).
    std::string importer;
    unsigned import_concurrency = 2;
    std::chrono::milliseconds import_timeout{30'000};
    std::uint64_t import_memory_mib = 2048;
    std::uint64_t import_max_output_bytes = 256ull << 20;
    std::chrono::milliseconds drain_timeout{30'000}; // SIGTERM: queued and running jobs
    std::uint64_t result_cache_bytes = 64ull << 20;  // /v1/render results by ETag; 0: none
    std::uint64_t mesh_cache_bytes = 256ull << 20;   // parsed explicit meshes by text; 0: none
    // Meshes uploaded by POST /v1/meshes (docs/limits.md says why 256 MiB); 0: none are kept,
    // every upload is 413 too_large.
    std::uint64_t mesh_store_bytes = 256ull << 20;

    // --cors-origin (repeatable): the origins whose pages may call the API from a browser,
    // "scheme://host[:port]" or "*" for any; empty: no CORS headers, and OPTIONS is 405.
    std::vector<std::string> cors_origins;

    // The shared job store (docs/scaling.md): --job-store redis://HOST:PORT[/DB] puts /v1/jobs
    // in Redis, shared by every replica; empty: in this process (job_store.hpp).
    std::string job_store;
    // --instance: this replica's name in logs, metrics and job records; empty: HOST-PID.
    std::string instance;
    // --log-format: stderr's lines as text (a timestamp and the words) or one JSON object each.
    log_format log_output_format = log_format::text;
    std::chrono::milliseconds job_store_timeout{1000}; // connect and every Redis round trip
    // An uploaded mesh's time to live in the shared store, renewed by each upload and read of
    // it (docs/scaling.md): a day.
    std::chrono::milliseconds shared_mesh_ttl{86'400'000};
    // A job whose holder has not renewed its claim for this long is taken by another replica.
    std::chrono::milliseconds claim_after{5000};
    std::uint32_t max_deliveries = 3; // a job handed to renderers more often fails instead
    // The shared stream's bounds (503 queue_full past them): jobs queued or running over all
    // replicas, and the bytes of their scenes.
    std::uint64_t job_stream_max_length = 1024;
    std::uint64_t job_stream_max_bytes = 256ull << 20;

    // --static: the web front-end's folder, canonical (every symlink resolved); empty: none,
    // and "/" is 404.
    std::string static_dir;
};

// The number of render workers when --workers is not given, from the core count. On Mesa
// llvmpipe every context already rasterises with LP_NUM_THREADS threads (default: one per
// core), so one worker keeps a small machine busy; more workers only pay off where there are
// enough cores for workers x rasteriser threads to stay near the core count.
unsigned default_worker_count(unsigned cores);

// LP_NUM_THREADS for `workers` workers on `cores` cores: workers x threads ~ cores.
unsigned rasteriser_threads(unsigned cores, unsigned workers);

} // namespace halfway::server
