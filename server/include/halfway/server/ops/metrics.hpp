#pragma once

// The counters, histograms and gauges of GET /metrics (docs/protocol.md section 7), written in the
// Prometheus text exposition format 0.0.4 and named by the Prometheus naming guide: durations in
// seconds (`_seconds` histograms), counters ending in `_total`, `halfway_build_info`, and the
// `process_*` metrics the Prometheus client libraries define, read from /proc/self.

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

namespace halfway::server {

// How a job whose end a worker decided adds to the counters (from jobs/render_job.hpp's
// job_outcome): how it ended, its timings and its cache use.
struct finished_job {
    enum class ending { done, failed, deadline_exceeded };
    ending end = ending::done;
    double render_ms = 0; // render and read-back
    double encode_ms = 0;
    // Whether the render found its shader program compiled; empty when none was looked up.
    std::optional<bool> program_cache_hit;
    std::uint32_t geometry_cache_hits = 0;
    std::uint32_t geometry_cache_misses = 0;
};

// What the scrape reads from elsewhere at the moment it is made (not stored here).
struct metrics_gauges {
    std::size_t queue_depth = 0;
    unsigned busy_workers = 0;
    unsigned ready_workers = 0;
    std::uint64_t result_store_bytes = 0;   // job_store::bytes()
    std::size_t stored_jobs = 0;            // job_store::size(): /v1/jobs records, live and ended
    std::uint64_t result_cache_bytes = 0;   // result_cache::bytes()
    std::uint64_t mesh_cache_bytes = 0;     // protocol::mesh_cache::bytes()
    std::uint64_t mesh_cache_hits = 0;      // protocol::mesh_cache::hits()
    std::uint64_t mesh_cache_misses = 0;    // protocol::mesh_cache::misses()
    std::uint64_t geometry_cache_bytes = 0; // worker_pool::geometry_cache_bytes()
    // The meshes of POST /v1/meshes (protocol::mesh_store::counters).
    std::uint64_t mesh_store_bytes = 0;
    std::uint64_t mesh_store_entries = 0;
    std::uint64_t mesh_store_hits = 0;
    std::uint64_t mesh_store_misses = 0;
    std::uint64_t mesh_store_evictions = 0;
    std::string_view instance;             // app_state::instance (halfway_instance_info)
    std::string_view job_store = "memory"; // "memory" or "redis"
    // A shared job store only: whether it can be reached, and the stream's length (jobs queued
    // or running over every replica) as last sampled.
    std::optional<bool> job_store_up;
    std::optional<std::uint64_t> job_stream_length;
};

// Threading: requests and rejected jobs are counted on the I/O thread, finished jobs on the
// session strands (also the I/O thread today), and a scrape can come at any time. One mutex
// guards everything: an update is a few additions under a lock that is never contended for
// long (a handful of updates per request, against renders of milliseconds), and, unlike
// independent atomics, it gives every scrape a consistent snapshot: a histogram's +Inf bucket
// always equals its _count, and jobs_total{done} always equals render_seconds's _count.
// The callers measure in milliseconds (as Server-Timing and the job status report them); the
// registry keeps and writes seconds.
class metrics_registry {
public:
    enum class cancel_reason { disconnect, deleted, shutdown };
    // Where in a worker's handling of a job an exception was caught (worker_pool.hpp).
    enum class fault_stage { render, encode, complete };

    // Bucket upper bounds in seconds, shared by the histograms: from sub-ms answers (/healthz,
    // cached 304s) to multi-second renders of large MSAA scenes.
    static constexpr std::array<double, 14> bucket_bounds_seconds{
        0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10};

    // One answered request, `ms` after its headers were read. `route` is a route template
    // ("/v1/render") or "other"; callers never pass a raw path, so unknown paths cannot grow
    // the label set (of halfway_http_requests_total nor of the duration histogram).
    void count_request(std::string_view route, unsigned code, double ms);
    // A job the queue refused (queue_full or shutting down).
    void count_rejected();
    // A job a worker took off the queue to run, or found past its deadline there: how long
    // it waited.
    void observe_queue_wait(double ms);
    // A job whose end a worker decided: done, failed, or deadline_exceeded when the worker
    // found the deadline passed (before or after rendering); its timings and program cache use.
    void count_finished(const finished_job& job);
    // A job ended as deadline_exceeded by someone else than a worker: a session's deadline
    // timer, or the job store reading a job past its deadline.
    void count_deadline_exceeded();
    // A job cancelled while queued or running.
    void count_cancelled(cancel_reason reason);
    // A worker's renderer destroyed and created anew (a lost context, a failed canary).
    void count_worker_restart();
    // A worker thread the watchdog gave up on (a render past --render-timeout-ms) and replaced.
    void count_worker_hung();
    // A render stopped part-way because its job ended meanwhile (deadline, client gone).
    void count_render_stopped();
    // An exception a worker caught while handling a job; the job failed with render_failed.
    void count_worker_fault(fault_stage stage);
    // One canary render (app_state.hpp): it matched the expected pixels or not.
    void count_canary(bool passed);
    // A /v1/render looked up in the result cache (result_cache.hpp).
    void count_result_cache(bool hit);
    // A /v1/render past the result cache: it joined an identical render in flight (hit) or
    // led its own (miss); render_flights.hpp.
    void count_single_flight(bool joined);
    // The shared job store (redis_job_service.hpp): a job this replica claimed from another
    // replica's pending entries (it died or stalled past --claim-after-ms); a job failed past
    // --max-deliveries; a Redis round trip, and whether it worked.
    void count_job_claimed();
    void count_deliveries_exhausted();
    // One model body of POST /v1/meshes through the importer process, `ms` from its start to
    // its end; `outcome` is "imported", "refused", "stopped" (a bound or a crash) or
    // "not_started" (model_import_process.hpp).
    enum class import_outcome { imported, refused, stopped, not_started };
    void observe_model_import(import_outcome outcome, double ms);
    void observe_job_store_round_trip(double ms, bool ok);
    // A connection admitted (+1) or ended (-1): the halfway_connections gauge.
    void add_connections(int change);

    // The whole exposition, for the gauges given.
    std::string exposition(const metrics_gauges& gauges) const;

private:
    struct histogram {
        // Per bucket (not cumulative); the last one is +Inf.
        std::array<std::uint64_t, bucket_bounds_seconds.size() + 1> counts{};
        double sum = 0; // seconds
        std::uint64_t count = 0;
        void observe_ms(double ms);
    };
    // The _bucket, _sum and _count samples of one histogram; `labels` (`route="/v1/render"`)
    // One cache's row of halfway_cache_hits_total and halfway_cache_misses_total.
    struct cache_count {
        std::string_view name;
        std::uint64_t hits = 0;
        std::uint64_t misses = 0;
    };
    // Every cache's row, in the order the exposition writes them; called under mutex_.
    std::array<cache_count, 5> cache_counts(const metrics_gauges& gauges) const;
    // The steps of exposition(), in the order they write; each is called under mutex_.
    void write_request_counts(std::string& out) const;
    void write_job_counts(std::string& out) const;
    void write_worker_counts(std::string& out) const;
    void write_durations(std::string& out) const;
    void write_identity(std::string& out, const metrics_gauges& gauges) const;
    void write_shared_store(std::string& out, const metrics_gauges& gauges) const;
    void write_load_gauges(std::string& out, const metrics_gauges& gauges) const;
    void write_cache_figures(std::string& out, const metrics_gauges& gauges) const;
    // go before each bucket's le.
    static void write_histogram_samples(std::string& out, std::string_view name,
                                        std::string_view labels, const histogram& values);
    static void write_histogram(std::string& out, std::string_view name, std::string_view help,
                                const histogram& values);

    mutable std::mutex mutex_; // guards every member below
    std::map<std::pair<std::string, unsigned>, std::uint64_t> requests_;
    std::uint64_t jobs_done_ = 0;
    std::uint64_t jobs_failed_ = 0;
    std::uint64_t jobs_rejected_ = 0;
    std::uint64_t jobs_cancelled_disconnect_ = 0;
    std::uint64_t jobs_cancelled_deleted_ = 0;
    std::uint64_t jobs_cancelled_shutdown_ = 0;
    std::uint64_t jobs_deadline_exceeded_ = 0;
    std::uint64_t worker_restarts_ = 0;
    std::uint64_t worker_hangs_ = 0;
    std::uint64_t renders_stopped_ = 0;
    std::array<std::uint64_t, 3> worker_faults_{}; // by fault_stage
    std::uint64_t canaries_passed_ = 0;
    std::uint64_t canaries_failed_ = 0;
    std::uint64_t program_cache_hits_ = 0;
    std::uint64_t program_cache_misses_ = 0;
    std::uint64_t result_cache_hits_ = 0;
    std::uint64_t result_cache_misses_ = 0;
    std::uint64_t flight_joins_ = 0;
    std::uint64_t geometry_cache_hits_ = 0;
    std::uint64_t geometry_cache_misses_ = 0;
    std::uint64_t flight_leads_ = 0;
    std::int64_t connections_ = 0;
    std::uint64_t jobs_claimed_ = 0;
    std::uint64_t deliveries_exhausted_ = 0;
    std::uint64_t job_store_errors_ = 0;
    histogram job_store_round_trip_;
    std::array<std::uint64_t, 4> model_imports_{}; // by import_outcome
    histogram model_import_;
    histogram queue_wait_;
    histogram render_;
    histogram encode_;
    std::map<std::string, histogram, std::less<>> request_by_route_;
};

// The process_* metrics of the Prometheus client libraries (process_cpu_seconds_total,
// process_resident_memory_bytes, ...) plus process_threads, for this process, read from
// /proc/self (on a system without /proc, none of them); then glibc malloc's heap figures
// (halfway_heap_in_use_bytes, halfway_heap_held_bytes) where malloc is glibc's.
std::string process_exposition();

} // namespace halfway::server
