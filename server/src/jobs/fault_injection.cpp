#include <halfway/server/jobs/fault_injection.hpp>

#include <thread>

namespace halfway::server {

namespace {

// Whether the `jobs`th job is one that "every `n`th job" picks.
bool every(std::uint32_t n, std::uint64_t jobs) {
    return n != 0 && jobs % n == 0;
}

} // namespace

fault_injector::fault_injector(const fault_plan& plan)
    : plan_(plan), canary_failures_left_(plan.canary_failures) {}

bool fault_injector::worker_faults::should(fault_point where) {
    const fault_plan& plan = injector_->plan_;
    switch (where) {
    case fault_point::hang:
        return every(plan.hang_every, jobs_);
    case fault_point::alloc:
        return every(plan.alloc_fault_every, jobs_);
    case fault_point::context_loss:
        return every(plan.context_loss_every, jobs_);
    case fault_point::encode:
        return every(plan.encode_fault_every, jobs_);
    case fault_point::complete:
        return every(plan.complete_fault_every, jobs_);
    case fault_point::canary:
        return injector_->take_canary_failure();
    }
    return false;
}

bool fault_injector::take_canary_failure() {
    auto remaining = canary_failures_left_.load();
    while (remaining > 0 &&
           !canary_failures_left_.compare_exchange_weak(remaining, remaining - 1)) {
    }
    return remaining > 0;
}

void fault_injector::delay_completion() const {
    if (plan_.complete_delay.count() > 0) {
        std::this_thread::sleep_for(plan_.complete_delay);
    }
}

void fault_injector::hang_for_ever() {
    while (true) {
        std::this_thread::sleep_for(std::chrono::seconds(1));
    }
}

} // namespace halfway::server
