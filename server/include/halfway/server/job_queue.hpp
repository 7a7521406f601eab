#pragma once

#include <halfway/server/render_job.hpp>

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <mutex>
#include <optional>

namespace halfway::server {

// The bounded queue between the I/O thread and the render workers: jobs waiting, beyond the
// running ones (limits.queue_capacity). try_push never waits, so a full queue is a 503 at once
// rather than a client left hanging (cpp-httplib's max_queued_requests).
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

    explicit job_queue(std::size_t capacity);

    // On `full` or `closed` the job is dropped here and its callback never runs: the caller
    // answers the request itself.
    push_result try_push(render_job job);
    // Waits until a job is there (then takes it), the queue is closed and empty, or `until`.
    pop_result pop(std::chrono::steady_clock::time_point until);
    // No more pushes; pop() keeps handing out what is queued, then reports closed.
    void close();

    std::size_t depth() const;
    std::size_t capacity() const { return capacity_; }
    bool full() const;

private:
    // Drops jobs that ended while waiting. Called with mutex_ held.
    void drop_ended() const;

    mutable std::mutex mutex_;
    std::condition_variable changed_;
    mutable std::deque<render_job> jobs_;
    const std::size_t capacity_;
    bool closed_ = false;
};

} // namespace halfway::server
