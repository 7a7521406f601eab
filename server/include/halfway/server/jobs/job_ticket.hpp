#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <string_view>

namespace halfway::server {

// Where a job is. `queued` and `running` are live; the other four are final, and a job
// reaches exactly one of them, once.
enum class job_phase : std::uint8_t {
    queued,
    running,
    done,
    failed,
    cancelled,         // DELETE, or a /v1/render client that went away
    deadline_exceeded, // queue wait plus render ran past the request's deadline
};

constexpr bool is_final(job_phase phase) {
    return phase != job_phase::queued && phase != job_phase::running;
}

// The `status` of GET /v1/jobs/{id} (docs/protocol.md section 1): a deadline is a failure there,
// with the error deadline_exceeded.
std::string_view status_name(job_phase phase);

// The one piece of state that the I/O side and the render worker share for a job. Every
// decision about how a job ends is a compare-and-swap on it, so exactly one party decides:
// the worker with its result, a deadline timer, a client that went away, or a DELETE. Only
// that party answers, stores and counts the job; the others find try_finish false and leave
// it alone (a result that lost is discarded).
//
// Threading: every member is safe from any thread.
class job_ticket {
public:
    using clock = std::chrono::steady_clock;

    explicit job_ticket(clock::time_point deadline) : deadline_(deadline) {}

    job_phase phase() const { return phase_.load(); }
    // Queue wait plus render must end by then.
    clock::time_point deadline() const { return deadline_; }

    // queued -> running, when a worker takes the job; false when the job ended while it
    // waited (cancelled, or its deadline decided by someone else).
    bool try_start() {
        auto expected = job_phase::queued;
        return phase_.compare_exchange_strong(expected, job_phase::running);
    }
    // queued or running -> `final_phase`; false when the job had already ended.
    bool try_finish(job_phase final_phase) {
        auto current = phase_.load();
        while (!is_final(current)) {
            if (phase_.compare_exchange_weak(current, final_phase)) {
                return true;
            }
        }
        return false;
    }

private:
    std::atomic<job_phase> phase_{job_phase::queued};
    const clock::time_point deadline_;
};

} // namespace halfway::server
