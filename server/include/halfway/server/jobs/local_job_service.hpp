#pragma once

#include <halfway/server/jobs/job_queue.hpp>
#include <halfway/server/jobs/job_service.hpp>
#include <halfway/server/jobs/job_store.hpp>
#include <halfway/server/ops/metrics.hpp>

#include <atomic>
#include <cstddef>
#include <string>

namespace halfway::server {

// The default job service: jobs wait in this daemon's queue, its workers render them and
// job_store keeps their records and results in this process (lost with it). Every answer is
// given at once, from inside the call: nothing here waits on anything.
class local_job_service final : public job_service {
public:
    // `in_flight`: the drain's count of jobs not ended (app_state::renders_in_flight);
    // `draining`: set on SIGTERM.
    local_job_service(job_store::budget limits, job_queue& queue, metrics_registry& metrics,
                      std::atomic<std::size_t>& in_flight, const std::atomic<bool>& draining);

    void submit(job_submission job, net::any_io_executor executor,
                std::function<void(submit_answer)> done) override;
    void find(std::string id, bool with_image, net::any_io_executor executor,
              std::function<void(find_answer)> done) override;
    void remove(std::string id, net::any_io_executor executor,
                std::function<void(remove_answer)> done) override;
    std::size_t cancel_queued() override;
    std::optional<std::string> unavailable_reason() const override { return std::nullopt; }
    nlohmann::json describe() const override;
    std::uint64_t stored_bytes() override;
    std::size_t stored_jobs() override;

private:
    job_store store_;
    job_queue& queue_;
    metrics_registry& metrics_;
    std::atomic<std::size_t>& in_flight_;
    const std::atomic<bool>& draining_;
};

} // namespace halfway::server
