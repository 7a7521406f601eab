#include <halfway/server/jobs/job_queue.hpp>

#include <algorithm>

namespace halfway::server {

job_queue::job_queue(bounds limits) : bounds_(limits) {}

void job_queue::drop_ended() const {
    // Destroying a job's callback only releases weak references and a ticket, so doing it
    // under the lock is cheap; nothing it holds can call back into the queue.
    jobs_.erase(std::remove_if(jobs_.begin(), jobs_.end(),
                               [](const render_job& job) { return is_final(job.ticket->phase()); }),
                jobs_.end());
    recount();
}

void job_queue::recount() const {
    cost_ = 0;
    bytes_ = 0;
    for (const auto& job : jobs_) {
        cost_ += job.cost_ms;
        bytes_ += job.bytes;
    }
}

bool job_queue::fits(const render_job& job) const {
    if (jobs_.empty()) {
        return bounds_.jobs > 0;
    }
    return jobs_.size() < bounds_.jobs && cost_ + job.cost_ms <= bounds_.cost_ms &&
           bytes_ + job.bytes <= bounds_.bytes;
}

job_queue::push_result job_queue::try_push(render_job job) {
    {
        const std::lock_guard lock(mutex_);
        if (closed_) {
            return push_result::closed;
        }
        if (!fits(job)) {
            drop_ended();
        }
        if (!fits(job)) {
            return push_result::full;
        }
        cost_ += job.cost_ms;
        bytes_ += job.bytes;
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
    cost_ -= job.cost_ms;
    bytes_ -= job.bytes;
    if (jobs_.empty()) {
        cost_ = 0; // no drift from summing and subtracting doubles
    }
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
    return jobs_.size() >= bounds_.jobs;
}

double job_queue::queued_cost_ms() const {
    const std::lock_guard lock(mutex_);
    drop_ended();
    return cost_;
}

std::uint64_t job_queue::queued_bytes() const {
    const std::lock_guard lock(mutex_);
    drop_ended();
    return bytes_;
}

} // namespace halfway::server
