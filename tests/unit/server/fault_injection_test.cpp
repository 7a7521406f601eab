#include <halfway/server/jobs/fault_injection.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <string>
#include <thread>
#include <vector>

namespace halfway::server {
namespace {

// The job points a worker asks at for each of `jobs` jobs, as a string of 0s and 1s.
std::string picks(fault_injector::worker_faults& faults, fault_point where, int jobs) {
    std::string picked;
    for (int i = 0; i < jobs; ++i) {
        faults.count_job();
        picked += faults.should(where) ? '1' : '0';
    }
    return picked;
}

TEST(FaultInjection, AnEmptyPlanInjectsNothing) {
    fault_injector injector(fault_plan{});
    auto faults = injector.for_worker();
    for (const auto where : {fault_point::hang, fault_point::alloc, fault_point::context_loss,
                             fault_point::encode, fault_point::complete, fault_point::canary}) {
        EXPECT_EQ(picks(faults, where, 6), "000000");
    }
}

TEST(FaultInjection, EveryNthJobOfAWorkerCountingFromItsFirst) {
    fault_plan plan;
    plan.hang_every = 2;
    plan.alloc_fault_every = 3;
    plan.context_loss_every = 1;
    fault_injector injector(plan);
    auto hanging = injector.for_worker();
    EXPECT_EQ(picks(hanging, fault_point::hang, 6), "010101");
    auto faults = injector.for_worker();
    EXPECT_EQ(picks(faults, fault_point::alloc, 6), "001001");
    // Each point answers for the job taken last, asked as often as it likes.
    EXPECT_FALSE(faults.should(fault_point::encode));
    EXPECT_TRUE(faults.should(fault_point::alloc));
    EXPECT_TRUE(faults.should(fault_point::alloc));
    EXPECT_EQ(picks(faults, fault_point::context_loss, 3), "111");
}

TEST(FaultInjection, AThreadThatReplacesAnotherCountsAnew) {
    fault_plan plan;
    plan.encode_fault_every = 2;
    plan.complete_fault_every = 2;
    fault_injector injector(plan);
    auto first = injector.for_worker();
    EXPECT_EQ(picks(first, fault_point::encode, 3), "010");
    auto replacement = injector.for_worker();
    EXPECT_EQ(picks(replacement, fault_point::complete, 2), "01");
}

TEST(FaultInjection, TheFirstNCanariesOverAllWorkersFail) {
    fault_plan plan;
    plan.canary_failures = 100;
    fault_injector injector(plan);
    std::atomic<int> failed{0};
    std::vector<std::thread> threads;
    for (int t = 0; t < 4; ++t) {
        threads.emplace_back([&] {
            auto faults = injector.for_worker();
            for (int i = 0; i < 50; ++i) {
                failed += faults.should(fault_point::canary) ? 1 : 0;
            }
        });
    }
    for (auto& thread : threads) {
        thread.join();
    }
    EXPECT_EQ(failed.load(), 100);
    auto faults = injector.for_worker();
    EXPECT_FALSE(faults.should(fault_point::canary));
}

TEST(FaultInjection, TheCompletionDelayWaitsItsTime) {
    fault_plan plan;
    plan.complete_delay = std::chrono::milliseconds(20);
    const fault_injector injector(plan);
    const auto start = std::chrono::steady_clock::now();
    injector.delay_completion();
    EXPECT_GE(std::chrono::steady_clock::now() - start, plan.complete_delay);
}

} // namespace
} // namespace halfway::server
