#pragma once

#include <halfway/server/jobs/render_job.hpp>

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <limits>
#include <mutex>
#include <optional>

namespace halfway::server {

// The bounded queue between the I/O thread and the render workers: jobs waiting, beyond the
// running ones. Bounded three ways: by count (limits.queue_capacity), by the predicted work
// waiting (--max-queued-cost-ms, the sum of the jobs' cost_ms) and by the request bytes their
// scenes came from (--max-queued-bytes). try_push never waits, so a full queue is a 503 at once
// rather than a client left hanging (cpp-httplib's max_queued_requests). A job alone is always
// admitted to an empty queue whatever its cost (admission already refused the too costly).
//
// A job whose ticket ended while it waited (its client went away, a DELETE, its deadline) is
// dead weight: it is dropped as soon as the queue looks at its size, so it never holds a slot
// that a live request could use, and depth() counts live jobs only.
//
// Threading: every member is safe from any thread; one mutex guards the deque.
class job_queue {
public:
    enum class push_result { queued, full, closed };
    struct pop_result {
        std::optional<render_job> job; // empty: the wait ended without a job
        bool closed = false;           // closed and drained: the worker ends
    };

    struct bounds {
        std::size_t jobs = 64;
        double cost_ms = std::numeric_limits<double>::infinity();
        std::uint64_t bytes = std::numeric_limits<std::uint64_t>::max();
    };
    explicit job_queue(std::size_t capacity) : job_queue(bounds{.jobs = capacity}) {}
    explicit job_queue(bounds limits);

    // On `full` or `closed` the job is dropped here and its callback never runs: the caller
    // answers the request itself.
    push_result try_push(render_job job);
    // Waits until a job is there (then takes it), the queue is closed and empty, or `until`.
    pop_result pop(std::chrono::steady_clock::time_point until);
    // No more pushes; pop() keeps handing out what is queued, then reports closed.
    void close();
    // Every job still waiting whose ticket `decide` ends (it calls try_finish and says whether
    // it won) is taken out; returns how many. For the shutdown: jobs nobody waits on.
    template <typename Decide>
    std::size_t remove_if_ended_by(Decide decide) {
        const std::lock_guard lock(mutex_);
        const auto before = jobs_.size();
        std::erase_if(jobs_, [&](const render_job& job) { return decide(job); });
        recount();
        return before - jobs_.size();
    }

    std::size_t depth() const;
    std::size_t capacity() const { return bounds_.jobs; }
    const bounds& limits() const { return bounds_; }
    bool full() const;
    // The predicted work and the request bytes of the live jobs waiting.
    double queued_cost_ms() const;
    std::uint64_t queued_bytes() const;

private:
    // Drops jobs that ended while waiting. Called with mutex_ held.
    void drop_ended() const;
    // cost_ and bytes_ from jobs_. Called with mutex_ held.
    void recount() const;
    bool fits(const render_job& job) const;

    mutable std::mutex mutex_;
    std::condition_variable changed_;
    mutable std::deque<render_job> jobs_;
    mutable double cost_ = 0;
    mutable std::uint64_t bytes_ = 0;
    const bounds bounds_;
    bool closed_ = false;
};

} // namespace halfway::server
