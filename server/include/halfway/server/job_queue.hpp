#pragma once

#include <halfway/server/render_job.hpp>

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
// Threading: every member is safe from any thread; one mutex guards the deque.
class job_queue {
public:
    enum class push_result { queued, full, closed };

    explicit job_queue(std::size_t capacity);

    // On `full` or `closed` the job is dropped here and its callback never runs: the caller
    // answers the request itself.
    push_result try_push(render_job job);
    // Blocks until a job is there, then takes it; empty once closed and drained.
    std::optional<render_job> pop();
    // No more pushes; pop() keeps handing out what is queued, then returns empty.
    void close();

    std::size_t depth() const;
    std::size_t capacity() const { return capacity_; }
    bool full() const;

private:
    mutable std::mutex mutex_;
    std::condition_variable changed_;
    std::deque<render_job> jobs_;
    const std::size_t capacity_;
    bool closed_ = false;
};

} // namespace halfway::server
