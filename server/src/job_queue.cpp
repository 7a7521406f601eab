#include <halfway/server/job_queue.hpp>

namespace halfway::server {

job_queue::job_queue(std::size_t capacity) : capacity_(capacity) {}

job_queue::push_result job_queue::try_push(render_job job) {
    {
        const std::lock_guard lock(mutex_);
        if (closed_) {
            return push_result::closed;
        }
        if (jobs_.size() >= capacity_) {
            return push_result::full;
        }
        jobs_.push_back(std::move(job));
    }
    changed_.notify_one();
    return push_result::queued;
}

std::optional<render_job> job_queue::pop() {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [this] { return closed_ || !jobs_.empty(); });
    if (jobs_.empty()) {
        return std::nullopt;
    }
    render_job job = std::move(jobs_.front());
    jobs_.pop_front();
    return job;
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
    return jobs_.size();
}

bool job_queue::full() const {
    const std::lock_guard lock(mutex_);
    return jobs_.size() >= capacity_;
}

} // namespace halfway::server
