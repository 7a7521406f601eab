#pragma once

#include <halfway/server/jobs/job_service.hpp>
#include <halfway/server/jobs/job_store.hpp>
#include <halfway/server/jobs/job_ticket.hpp>
#include <halfway/server/jobs/redis_client.hpp>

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

class app_state;

// What the shared job store keeps in Redis, and how (docs/scaling.md, "The shared job store").
// Pure functions, tested without a Redis server.
namespace redis_jobs {

// The key layout. Every key starts with `prefix` ("halfway"); the DB of the URL separates
// deployments that share a server.
struct keys {
    explicit keys(std::string prefix = "halfway");
    std::string stream;        // PREFIX:jobs, the stream every replica consumes
    std::string group;         // "renderers", its consumer group (a consumer per --instance)
    std::string stream_bytes;  // PREFIX:jobs:bytes, scene bytes of the stream's entries
    std::string results;       // PREFIX:results, ended jobs by end time (ms), a sorted set
    std::string results_bytes; // PREFIX:results:bytes, what ended jobs are charged
    std::string charges;       // PREFIX:results:charges, each ended job's charge (a hash)
    std::string job_prefix;    // PREFIX:job:, followed by the id: a job's record (a hash)
    std::string job(std::string_view id) const { return job_prefix + std::string(id); }
    // PREFIX:mesh:, followed by a mesh id (sha256:...): an uploaded mesh's canonical JSON (a
    // string, TTL --shared-mesh-ttl-ms, renewed by every upload and every read)
    std::string mesh_prefix;
    std::string mesh(std::string_view id) const { return mesh_prefix + std::string(id); }
};

// A job id as POST /v1/jobs makes them: 32 lower-case hex digits. Anything else is 404 without
// a round trip (and never becomes part of a key).
bool is_job_id(std::string_view id);

// The record's `status` field: queued, running, done, failed, cancelled, deadline_exceeded.
std::string_view status_field(job_phase phase);
std::optional<job_phase> phase_from_status_field(std::string_view text);

// The fields an ended job's record gets from its worker's outcome (the image among them when
// done), as the finish script writes them.
std::vector<std::pair<std::string, std::string>> finished_fields(job_phase phase,
                                                                 const job_outcome& outcome);
// The fields GET reads, in order; `with_image` adds "image" last.
std::span<const std::string_view> view_fields(bool with_image);
// A job_view from the values of view_fields (nullopt: the field is not set). Throws redis_error
// for a record that is not one this code writes.
job_store::job_view decode_view(std::string id, std::span<const std::optional<std::string>> values);

} // namespace redis_jobs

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
    redis_job_service(app_state& state, job_store::budget retention);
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

    // The consumer thread.
    void consume();
    void connect_consumer(redis_connection& connection);
    void take(redis_connection& connection, redis_value entries, bool claimed);
    void heartbeat(redis_connection& connection);
    void housekeeping(redis_connection& connection);
    std::size_t free_slots();
    // On the parse pool: parse a taken job's scene and queue it; write a worker's outcome.
    void queue_taken(std::string id, std::string scene, std::int64_t now_ms, std::int64_t posted_ms,
                     std::int64_t deadline_ms, renderer::image_format format);
    void store_outcome(const std::string& id, job_outcome outcome);
    void release(const std::string& id);
    std::string new_id();

    app_state& state_;
    const job_store::budget retention_;
    const redis_endpoint endpoint_;
    const redis_jobs::keys keys_;
    const std::string retention_ms_;
    const std::string result_bytes_bound_;
    const std::chrono::milliseconds heartbeat_every_;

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
