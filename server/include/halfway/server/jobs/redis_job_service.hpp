#pragma once

#include <halfway/server/http/net.hpp>
#include <halfway/server/jobs/job_queue.hpp>
#include <halfway/server/jobs/job_service.hpp>
#include <halfway/server/jobs/job_store.hpp>
#include <halfway/server/jobs/job_ticket.hpp>
#include <halfway/server/jobs/redis_client.hpp>
#include <halfway/server/jobs/redis_job_fields.hpp>
#include <halfway/server/jobs/scene_pricing.hpp>
#include <halfway/server/jobs/worker_pool.hpp>
#include <halfway/server/ops/metrics.hpp>

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

namespace halfway::server {

// The settings of the shared job store: the daemon's (server_config.hpp, where their defaults
// are), copied by app_state.
struct redis_job_settings {
    std::string url;                             // --job-store, redis://...
    std::chrono::milliseconds timeout{};         // --job-store-timeout-ms
    std::chrono::milliseconds claim_after{};     // --claim-after-ms
    std::uint32_t max_deliveries = 0;            // --max-deliveries
    std::uint64_t stream_max_length = 0;         // --job-stream-max-length
    std::uint64_t stream_max_bytes = 0;          // --job-stream-max-bytes
    std::chrono::milliseconds shared_mesh_ttl{}; // --shared-mesh-ttl-ms
    unsigned parse_threads = 0;  // --parse-threads: bounds the idle connections kept
    job_store::budget retention; // result_retention_s and result_retention_bytes
};

// What the shared job store uses of the daemon besides its settings; every member outlives
// the service (app_state holds them all and stops the service first).
struct redis_job_dependencies {
    redis_job_settings settings;
    std::string instance;       // this replica's name (--instance): logs, consumer, records
    job_queue& queue;           // where taken jobs are rendered, next to /v1/render work
    const worker_pool& workers; // how many take from the stream at once
    metrics_registry& metrics;
    net::thread_pool& parsers;           // request round trips, scene parses and outcome writes
    scene_sources scenes;                // what a taken job's scene is parsed and priced with
    const std::atomic<bool>& draining;   // set: nothing more is taken from the stream
    std::atomic<std::size_t>& in_flight; // the drain waits for the jobs held here too
};

// The shared job store (--job-store redis://...): /v1/jobs of every replica in one Redis.
//
// - POST: the record (a hash, TTL deadline + retention) and a stream entry holding the scene's
//   JSON text are written by one script, which first checks the stream's bounds (queue_full).
// - Every replica's consumer thread reads the stream in the consumer group as long as it has a
//   free worker, marks the job running under its --instance, parses the scene on the parse
//   pool and queues it locally; the worker's outcome is written back by the finish script
//   (first finisher wins: a job already ended is left as it is), which also acknowledges and
//   deletes the entry.
// - A holder renews its claim on the entries it holds every heartbeat (XCLAIM, idle 0); an
//   entry idle past --claim-after-ms belongs to a replica that died or stalled and is claimed
//   by another (XAUTOCLAIM) and rendered again, at most --max-deliveries times in all.
// - DELETE, the deadline and the end of a job are decided by scripts on the record; the holder
//   learns of a cancellation at its next heartbeat and stops the render (job_ticket).
// - Redis unreachable: job requests get 503 job_store_unavailable at once (no round trip while
//   the store is known down), /readyz says why; the consumer thread reconnects with bounded
//   back-off and logs at most once a second.
//
// Threading: request round trips run on the parse pool (never on the I/O thread) over a pool of
// connections; the consumer thread has its own connection; every member is thread-safe.
class redis_job_service final : public job_service {
public:
    explicit redis_job_service(redis_job_dependencies uses);
    ~redis_job_service() override;

    void submit(job_submission job, net::any_io_executor executor,
                std::function<void(submit_answer)> done) override;
    void find(std::string id, bool with_image, net::any_io_executor executor,
              std::function<void(find_answer)> done) override;
    void remove(std::string id, net::any_io_executor executor,
                std::function<void(remove_answer)> done) override;
    void start() override;
    void stop() override;
    std::size_t cancel_queued() override { return 0; }
    std::optional<std::string> unavailable_reason() const override;
    nlohmann::json describe() const override;
    std::uint64_t stored_bytes() override { return stored_bytes_.load(); }
    std::size_t stored_jobs() override { return stored_jobs_.load(); }
    void share_mesh(std::string_view id, std::string_view mesh_json) override;
    std::optional<std::string> shared_mesh(std::string_view id) override;
    bool unshare_mesh(std::string_view id) override;

    enum class script : std::size_t { add, start, finish, cancel, view, heartbeat, count };

private:
    // A job this replica took from the stream and has not finished.
    struct held_job {
        std::string entry; // its stream entry id
        std::uint64_t scene_bytes = 0;
        std::shared_ptr<job_ticket> ticket; // null until its scene is parsed
    };

    // A connection from the pool (`reused`) or a new one; throws redis_error while the store is
    // down, or when it cannot connect (and marks it down).
    redis_connection borrow(bool& reused);
    void give_back(redis_connection connection);
    // Runs `work` on a pooled connection; a reused connection that fails is retried once on a
    // fresh one (Redis restarted meanwhile). A failure marks the store down and rethrows.
    template <typename Work>
    auto with_connection(Work&& work) -> decltype(work(std::declval<redis_connection&>()));
    redis_reply run(redis_connection& connection, script which,
                    const std::vector<std::string_view>& keys,
                    const std::vector<std::string_view>& arguments);
    std::vector<std::string_view> job_keys(const std::string& job_key) const;
    std::vector<std::string_view> common_arguments(const std::string& id) const;
    redis_connection::observer observer();
    void mark_down(const std::string& reason);
    void mark_up();
    job_refusal unavailable(const std::string& why) const;
    void log(const std::string& text);

    // What the script `which` runs: the prelude, then its body (redis_scripts.hpp).
    static std::string script_source(script which);

    // The consumer thread (redis_job_consumer.cpp): reconnects, then rounds of heartbeat,
    // housekeeping, claiming stale entries and reading new ones, until stop().
    struct consumer_schedule {
        std::chrono::steady_clock::time_point next_heartbeat, next_claim, next_housekeeping;
        std::string claim_cursor = "0-0"; // where XAUTOCLAIM goes on
    };
    void consume();
    bool reconnect(redis_connection& connection, std::chrono::milliseconds& backoff);
    void connect_consumer(redis_connection& connection);
    void consume_round(redis_connection& connection, consumer_schedule& schedule);
    void claim_stale(redis_connection& connection, std::size_t count, consumer_schedule& schedule,
                     std::chrono::steady_clock::time_point now);
    void read_new(redis_connection& connection, std::size_t count);
    void take(redis_connection& connection, redis_value entries, bool claimed);
    void heartbeat(redis_connection& connection);
    void housekeeping(redis_connection& connection);
    std::size_t free_slots();
    // Until `how_long` has passed, a held job ended (a worker is free) or stop().
    void pause(std::chrono::milliseconds how_long);
    // On the parse pool: parse a taken job's scene and queue it; write a worker's outcome
    // (redis_job_service.cpp, for it runs the finish script on a pooled connection).
    void queue_taken(std::string id, std::string scene, std::int64_t now_ms, std::int64_t posted_ms,
                     std::int64_t deadline_ms, renderer::image_format format);
    void store_outcome(const std::string& id, job_outcome outcome);
    // A held job is no longer this replica's: the consumer may take another.
    void release(const std::string& id);
    std::string new_id();

    const redis_job_dependencies uses_;
    const redis_job_settings& settings_ = uses_.settings;
    const redis_endpoint endpoint_;
    const redis_jobs::keys keys_;
    const std::string retention_ms_;
    const std::string result_bytes_bound_;
    const std::chrono::milliseconds heartbeat_every_;
    // How often the consumer looks for entries idle past --claim-after-ms (XAUTOCLAIM).
    const std::chrono::milliseconds claim_every_;

    std::mutex pool_mutex_;
    std::vector<redis_connection> idle_;

    mutable std::mutex health_mutex_;
    std::optional<std::string> down_reason_; // nullopt: up
    std::chrono::steady_clock::time_point down_since_;

    std::mutex scripts_mutex_;
    std::array<std::string, static_cast<std::size_t>(script::count)> shas_;

    std::mutex held_mutex_;
    std::map<std::string, held_job> held_;
    std::uint64_t releases_ = 0;   // held jobs ended so far
    std::condition_variable wake_; // a held job ended, or stop()

    std::mutex log_mutex_;
    std::chrono::steady_clock::time_point last_log_{};
    std::uint64_t suppressed_logs_ = 0;

    std::mutex id_mutex_;
    std::random_device entropy_;

    std::atomic<bool> stopping_{false};
    std::atomic<std::uint64_t> stored_bytes_{0};
    std::atomic<std::size_t> stored_jobs_{0};
    std::atomic<std::uint64_t> stream_length_{0};
    std::thread consumer_;
};

} // namespace halfway::server
