#pragma once

// The faults a test may inject into the render workers (docs/daemon.md, the --inject-* flags),
// behind one seam: the workers ask a fault_injector at named points whether to fail there,
// and hold no counters of their own.

#include <atomic>
#include <chrono>
#include <cstdint>

namespace halfway::server {

// What to inject, as plain data; every field 0 = off.
struct fault_plan {
    // After every Nth job of a worker its renderer is treated as lost: that job answers 500
    // render_failed and the renderer is replaced.
    std::uint32_t context_loss_every = 0;
    // The first N canaries after start-up, over all workers, are judged failed whatever they
    // draw.
    std::uint32_t canary_failures = 0;
    // Every Nth job of a worker hangs: it sleeps for ever, deaf to its deadline and its
    // client, until the watchdog gives up on it.
    std::uint32_t hang_every = 0;
    // Every Nth job of a worker throws: std::bad_alloc from the render, an exception from the
    // encoder, or one from the job's completion callback before it runs.
    std::uint32_t alloc_fault_every = 0;
    std::uint32_t encode_fault_every = 0;
    std::uint32_t complete_fault_every = 0;
    // A worker waits this long between deciding a job's end and handing its outcome over, so
    // that the request's deadline falls in between (0: no wait).
    std::chrono::milliseconds complete_delay{0};
};

// The points where a worker asks whether to fail on purpose.
enum class fault_point : std::uint8_t {
    hang,         // before a job's render: fault_plan::hang_every
    alloc,        // after a job's render: fault_plan::alloc_fault_every
    context_loss, // after a job's render is watched: fault_plan::context_loss_every
    encode,       // before a job's encode: fault_plan::encode_fault_every
    complete,     // before a job's completion: fault_plan::complete_fault_every
    canary,       // a canary that passed, after start-up: fault_plan::canary_failures
};

// One pool's faults. The plan is fixed; the countdown of canaries to fail is shared by all the
// pool's workers (thread-safe), and each worker thread counts its own jobs in its worker_faults.
class fault_injector {
public:
    // One worker thread's side of the injector: the count of the jobs that thread took (the
    // Nth of "every Nth job of a worker"; a thread that replaces a hung one counts anew). Used
    // by its own thread only.
    class worker_faults {
    public:
        // The thread took its next job: the points of a job now answer for that one.
        void count_job() { ++jobs_; }
        // Whether to fail on purpose at `where`: for the job this thread took last, or, at
        // fault_point::canary, for this canary (which uses one of the plan's canary failures).
        bool should(fault_point where);

    private:
        friend class fault_injector;
        explicit worker_faults(fault_injector& injector) : injector_(&injector) {}
        fault_injector* injector_;
        std::uint64_t jobs_ = 0;
    };

    explicit fault_injector(const fault_plan& plan);
    fault_injector(const fault_injector&) = delete;
    fault_injector& operator=(const fault_injector&) = delete;

    // A new worker thread's faults, its job count at 0.
    worker_faults for_worker() { return worker_faults(*this); }
    // Waits fault_plan::complete_delay (0: returns at once). Any thread.
    void delay_completion() const;
    // What fault_point::hang does: sleeps for ever, deaf to everything.
    [[noreturn]] static void hang_for_ever();

private:
    // Whether to fail this canary: true for the first plan_.canary_failures calls.
    bool take_canary_failure();

    const fault_plan plan_;
    std::atomic<std::uint32_t> canary_failures_left_;
};

} // namespace halfway::server
