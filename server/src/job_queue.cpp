#include <halfway/server/job_queue.hpp>

#include <algorithm>

namespace halfway::server {

job_queue::job_queue(std::size_t capacity) : capacity_(capacity) {}

void job_queue::drop_ended() const {
    // Destroying a job's callback only releases weak references and a ticket, so doing it
    // under the lock is cheap; nothing it holds can call back into the queue.
    jobs_.erase(std::remove_if(jobs_.begin(), jobs_.end(),
                               [](const render_job& job) { return is_final(job.ticket->phase()); }),
                jobs_.end());
}

job_queue::push_result job_queue::try_push(render_job job) {
    {
        const std::lock_guard lock(mutex_);
        if (closed_) {
            return push_result::closed;
        }
        if (jobs_.size() >= capacity_) {
            drop_ended();
        }
        if (jobs_.size() >= capacity_) {
            return push_result::full;
        }
        jobs_.push_back(std::move(job));
    }
    changed_.notify_one();
    return push_result::queued;
}

job_queue::pop_result job_queue::pop(std::chrono::steady_clock::time_point until) {
    std::unique_lock lock(mutex_);
    changed_.wait_until(lock, until, [this] { return closed_ || !jobs_.empty(); });
    if (jobs_.empty()) {
        return {.job = std::nullopt, .closed = closed_};
    }
    render_job job = std::move(jobs_.front());
    jobs_.pop_front();
    return {.job = std::move(job), .closed = false};
}

void job_queue::close() {
    {
        const std::lock_guard lock(mutex_);
        closed_ = true;
    }
    changed_.notify_all();
}

std::size_t job_queue::depth() const {
    const std::lock_guard lock(mutex_);
    drop_ended();
    return jobs_.size();
}

bool job_queue::full() const {
    const std::lock_guard lock(mutex_);
    drop_ended();
    return jobs_.size() >= capacity_;
}

} // namespace halfway::server
