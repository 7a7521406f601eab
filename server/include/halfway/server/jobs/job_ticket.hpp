#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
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

// Each phase's two spellings, one row per phase in the order of job_phase.
// - `api`: the `status` of GET /v1/jobs/{id} (docs/protocol.md section 1). A missed deadline is
//   a failure there, with the error deadline_exceeded, so that a client reads every failure
//   from one status and tells them apart by the error.
// - `stored`: the `status` field of a job's record in the shared store (redis_job_fields.hpp).
//   It keeps the phase itself, so that a record reads back as the phase it was written with;
//   the store's scripts test it for a live job and write `deadline_exceeded` when they decide
//   a deadline.
struct job_phase_names {
    job_phase phase;
    std::string_view api;
    std::string_view stored;
};
inline constexpr std::array<job_phase_names, 6> job_phase_table{{
    {job_phase::queued, "queued", "queued"},
    {job_phase::running, "running", "running"},
    {job_phase::done, "done", "done"},
    {job_phase::failed, "failed", "failed"},
    {job_phase::cancelled, "cancelled", "cancelled"},
    {job_phase::deadline_exceeded, "failed", "deadline_exceeded"},
}};
static_assert([] {
    for (std::size_t i = 0; i < job_phase_table.size(); ++i) {
        if (static_cast<std::size_t>(job_phase_table[i].phase) != i) {
            return false;
        }
    }
    return true;
}());

constexpr const job_phase_names& names_of(job_phase phase) {
    return job_phase_table[static_cast<std::size_t>(phase)];
}

// The `status` of GET /v1/jobs/{id}: job_phase_table's `api` spelling.
constexpr std::string_view status_name(job_phase phase) {
    return names_of(phase).api;
}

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
