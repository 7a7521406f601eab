#include <halfway/server/jobs/in_flight_token.hpp>
#include <halfway/server/jobs/local_job_service.hpp>

namespace halfway::server {

local_job_service::local_job_service(job_store::budget limits, job_queue& queue,
                                     metrics_registry& metrics, std::atomic<std::size_t>& in_flight,
                                     const std::atomic<bool>& draining)
    : store_(limits, metrics), queue_(queue), metrics_(metrics), in_flight_(in_flight),
      draining_(draining) {}

void local_job_service::submit(job_submission submission, net::any_io_executor,
                               std::function<void(submit_answer)> done) {
    const auto now = std::chrono::steady_clock::now();
    auto ticket = std::make_shared<job_ticket>(now + submission.deadline);
    const std::string id = store_.add(ticket, submission.format, std::move(submission.etag), now);
    render_job job;
    job.scene = std::move(submission.scene);
    job.format = submission.format;
    job.enqueued = now;
    job.cost_ms = submission.cost_ms;
    job.bytes = submission.bytes;
    job.ticket = std::move(ticket);
    // On the worker thread, straight into the (thread-safe) store. The token keeps the drain
    // waiting for the job for as long as the job exists, queued or running.
    job.complete = [store = &store_, id,
                    token = std::make_shared<in_flight_token>(in_flight_)](job_outcome outcome) {
        store->finish(id, std::move(outcome), std::chrono::steady_clock::now());
    };
    if (queue_.try_push(std::move(job)) != job_queue::push_result::queued) {
        store_.forget(id);
        metrics_.count_rejected();
        const bool draining = draining_.load();
        done({.id = std::nullopt,
              .refusal = {
                  .why = draining ? job_refusal::kind::draining : job_refusal::kind::queue_full,
                  .detail = draining ? std::string("the daemon is shutting down")
                                     : "the render queue is full (" +
                                           std::to_string(queue_.capacity()) + " jobs waiting)"}});
        return;
    }
    done({.id = id, .refusal = {}});
}

void local_job_service::find(std::string id, bool, net::any_io_executor,
                             std::function<void(find_answer)> done) {
    done({.job = store_.find(id, std::chrono::steady_clock::now()), .refusal = std::nullopt});
}

void local_job_service::remove(std::string id, net::any_io_executor,
                               std::function<void(remove_answer)> done) {
    done({.result = store_.remove(id, std::chrono::steady_clock::now()), .refusal = std::nullopt});
}

std::size_t local_job_service::cancel_queued() {
    return store_.cancel_queued(std::chrono::steady_clock::now());
}

nlohmann::json local_job_service::describe() const {
    return {{"kind", "memory"}};
}

std::uint64_t local_job_service::stored_bytes() {
    return store_.bytes(std::chrono::steady_clock::now());
}

std::size_t local_job_service::stored_jobs() {
    return store_.size(std::chrono::steady_clock::now());
}

} // namespace halfway::server
