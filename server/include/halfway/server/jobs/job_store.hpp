#pragma once

#include <halfway/protocol/byte_budget_lru.hpp>
#include <halfway/server/jobs/job_ticket.hpp>
#include <halfway/server/jobs/render_job.hpp>
#include <halfway/server/ops/metrics.hpp>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <unordered_map>

namespace halfway::server {

// A new job id: 128 random bits as 32 lowercase hex digits, the only form a job id takes in
// either job service (redis_jobs::is_job_id).
std::string random_job_id(std::random_device& entropy);

// The jobs of POST /v1/jobs and their results, within a time and a byte budget
// (limits.result_retention_s and result_retention_bytes, docs/daemon.md):
// - a job that has ended is kept for result_retention_s after it ended, however often it is
//   read (polling does not keep a result alive), then it is gone and its id is 404;
// - every ended job is charged its image bytes plus `record_overhead_bytes`, so that failed
//   and cancelled jobs are bounded too; past result_retention_bytes the least recently read
//   ended jobs go first (LRU);
// - an image larger than the whole budget is not kept: the job fails with too_large.
// Queued and running jobs are never evicted; the queue capacity bounds them.
//
// Every public member takes `now` and first drops what has expired by then, so the store needs
// no timer and tests control time.
//
// Threading: every member is safe from any thread; one mutex guards the records. A worker
// hands in its result directly from its own thread (finish()).
class job_store {
public:
    using clock = std::chrono::steady_clock;
    static constexpr std::uint64_t record_overhead_bytes = 512;

    struct budget {
        std::chrono::seconds retention{300};
        std::uint64_t bytes = 256ull << 20;
    };

    // One job as GET /v1/jobs/{id} and /image see it.
    struct job_view {
        std::string id;
        job_phase phase = job_phase::queued;
        renderer::image_format format = renderer::image_format::png;
        std::string etag;
        // Known once the job ended with a worker's outcome (not for a job cancelled or expired
        // while queued).
        std::optional<double> queue_ms, render_ms, encode_ms;
        std::optional<protocol::error_code> error; // failed or deadline_exceeded
        std::string detail;
        std::shared_ptr<const std::string> image; // done only
        std::string tessellation;                 // what "auto" chose, once rendered
        std::string shading_error;                // its Halfway-Error, once rendered
    };

    enum class delete_result { not_found, cancelled, removed };

    job_store(budget limits, metrics_registry& metrics);

    // A record for a job about to be pushed onto the queue; returns its id (128 random bits
    // as 32 hex digits: an id is the only thing that guards a result).
    std::string add(std::shared_ptr<job_ticket> ticket, renderer::image_format format,
                    std::string etag, clock::time_point now);
    // The push was refused: nobody has seen the id, the record goes.
    void forget(const std::string& id);
    // The worker's outcome for a job whose end it decided (its ticket's try_finish won).
    void finish(const std::string& id, job_outcome outcome, clock::time_point now);
    // Reading a job counts as using it for the LRU. A live job past its deadline ends here
    // as deadline_exceeded, so the status never says "queued" after the deadline has passed.
    std::optional<job_view> find(const std::string& id, clock::time_point now);
    // DELETE: a queued or running job is cancelled (its record stays, status `cancelled`, and
    // a running job's result is discarded when it comes); an ended job is removed.
    delete_result remove(const std::string& id, clock::time_point now);
    // Shutdown: every job no worker has taken yet is cancelled (status `cancelled`, with a
    // detail that says why) rather than rendered for nobody. Returns how many.
    std::size_t cancel_queued(clock::time_point now);

    // Bytes charged by ended jobs (the halfway_result_store_bytes gauge).
    std::uint64_t bytes(clock::time_point now);
    // Records, live and ended.
    std::size_t size(clock::time_point now);
    const budget& limits() const { return limits_; }

private:
    struct record {
        std::shared_ptr<job_ticket> ticket;
        renderer::image_format format = renderer::image_format::png;
        std::string etag;
        // queued until the store learns the end; running is read from the ticket.
        job_phase phase = job_phase::queued;
        std::optional<job_outcome> outcome; // without its bytes, which move to `image`
        bool timed = false;                 // the outcome is a worker's, with its timings
        std::shared_ptr<const std::string> image;
        clock::time_point ended;
    };
    using record_map = std::unordered_map<std::string, record>;
    using end_order = std::list<std::string>;

    // With mutex_ held: records `final_phase` as the end of a live record.
    void end(record_map::iterator entry, job_phase final_phase, clock::time_point now);
    void erase(record_map::iterator entry);
    void expire(clock::time_point now);
    std::string new_id();

    const budget limits_;
    metrics_registry& metrics_;
    std::mutex mutex_; // guards every member below
    record_map records_;
    end_order by_end_; // ended jobs, the earliest end first
    // Ended jobs, least recently read first, each charged its bytes and holding its place in
    // by_end_. An ended job larger than the whole budget is kept alone (end() says why).
    protocol::byte_budget_lru<std::string, end_order::iterator> ended_;
    std::random_device entropy_;
};

} // namespace halfway::server
