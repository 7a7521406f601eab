#include <halfway/server/jobs/job_queue.hpp>

#include <gtest/gtest.h>

#include <thread>

namespace halfway::server {
namespace {

using clock = std::chrono::steady_clock;

render_job make_job(std::shared_ptr<job_ticket> ticket = nullptr) {
    render_job job;
    job.enqueued = clock::now();
    job.ticket = ticket ? std::move(ticket)
                        : std::make_shared<job_ticket>(clock::now() + std::chrono::hours(1));
    return job;
}

TEST(JobQueue, RefusesPastItsCapacityAtOnce) {
    job_queue queue(2);
    EXPECT_EQ(queue.try_push(make_job()), job_queue::push_result::queued);
    EXPECT_EQ(queue.try_push(make_job()), job_queue::push_result::queued);
    EXPECT_TRUE(queue.full());
    EXPECT_EQ(queue.try_push(make_job()), job_queue::push_result::full);
    EXPECT_EQ(queue.depth(), 2u);
}

TEST(JobQueue, AJobThatEndedWhileWaitingGivesUpItsSlot) {
    job_queue queue(1);
    auto ticket = std::make_shared<job_ticket>(clock::now() + std::chrono::hours(1));
    ASSERT_EQ(queue.try_push(make_job(ticket)), job_queue::push_result::queued);
    ASSERT_EQ(queue.try_push(make_job()), job_queue::push_result::full);
    // Its client went away: the slot is free for a live request, and depth says so.
    ASSERT_TRUE(ticket->try_finish(job_phase::cancelled));
    EXPECT_EQ(queue.depth(), 0u);
    EXPECT_FALSE(queue.full());
    EXPECT_EQ(queue.try_push(make_job()), job_queue::push_result::queued);
}

TEST(JobQueue, PopHandsOutInOrderAndTimesOut) {
    job_queue queue(4);
    auto first = make_job();
    auto* first_ticket = first.ticket.get();
    ASSERT_EQ(queue.try_push(std::move(first)), job_queue::push_result::queued);
    ASSERT_EQ(queue.try_push(make_job()), job_queue::push_result::queued);
    auto popped = queue.pop(clock::now());
    ASSERT_TRUE(popped.job);
    EXPECT_EQ(popped.job->ticket.get(), first_ticket);
    ASSERT_TRUE(queue.pop(clock::now()).job);
    const auto before = clock::now();
    const auto empty = queue.pop(before + std::chrono::milliseconds(30));
    EXPECT_FALSE(empty.job);
    EXPECT_FALSE(empty.closed);
    EXPECT_GE(clock::now() - before, std::chrono::milliseconds(30));
}

TEST(JobQueue, CloseDrainsThenReportsClosed) {
    job_queue queue(4);
    ASSERT_EQ(queue.try_push(make_job()), job_queue::push_result::queued);
    queue.close();
    EXPECT_EQ(queue.try_push(make_job()), job_queue::push_result::closed);
    EXPECT_TRUE(queue.pop(clock::now() + std::chrono::hours(1)).job);
    const auto last = queue.pop(clock::now() + std::chrono::hours(1));
    EXPECT_FALSE(last.job);
    EXPECT_TRUE(last.closed);
}

TEST(JobQueue, CloseWakesAWaitingWorker) {
    job_queue queue(1);
    job_queue::pop_result result;
    std::thread worker([&] { result = queue.pop(clock::now() + std::chrono::hours(1)); });
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    queue.close();
    worker.join();
    EXPECT_TRUE(result.closed);
}

render_job costing(double cost_ms, std::uint64_t bytes,
                   std::shared_ptr<job_ticket> ticket = nullptr) {
    auto job = make_job(std::move(ticket));
    job.cost_ms = cost_ms;
    job.bytes = bytes;
    return job;
}

TEST(JobQueue, RefusesPastItsPredictedWork) {
    job_queue queue({.jobs = 10, .cost_ms = 100});
    EXPECT_EQ(queue.try_push(costing(60, 0)), job_queue::push_result::queued);
    EXPECT_EQ(queue.try_push(costing(50, 0)), job_queue::push_result::full);
    EXPECT_EQ(queue.try_push(costing(40, 0)), job_queue::push_result::queued);
    EXPECT_DOUBLE_EQ(queue.queued_cost_ms(), 100);
    ASSERT_TRUE(queue.pop(std::chrono::steady_clock::now()).job);
    EXPECT_DOUBLE_EQ(queue.queued_cost_ms(), 40);
    EXPECT_EQ(queue.try_push(costing(50, 0)), job_queue::push_result::queued);
}

TEST(JobQueue, RefusesPastItsBytes) {
    job_queue queue({.jobs = 10, .bytes = 1000});
    EXPECT_EQ(queue.try_push(costing(0, 600)), job_queue::push_result::queued);
    EXPECT_EQ(queue.try_push(costing(0, 500)), job_queue::push_result::full);
    EXPECT_EQ(queue.queued_bytes(), 600U);
}

// Admission already refused what no worker should take; a job past the queue's whole cost
// budget still runs when nothing waits, or it could never run at all.
TEST(JobQueue, AdmitsOneJobToAnEmptyQueueWhateverItCosts) {
    job_queue queue({.jobs = 10, .cost_ms = 1, .bytes = 1});
    EXPECT_EQ(queue.try_push(costing(1e6, 1 << 20)), job_queue::push_result::queued);
    EXPECT_EQ(queue.try_push(costing(0.5, 0)), job_queue::push_result::full);
}

TEST(JobQueue, AnEndedJobGivesBackItsCostAndBytes) {
    job_queue queue({.jobs = 10, .cost_ms = 100, .bytes = 100});
    auto ticket =
        std::make_shared<job_ticket>(std::chrono::steady_clock::now() + std::chrono::hours(1));
    ASSERT_EQ(queue.try_push(costing(90, 90, ticket)), job_queue::push_result::queued);
    ASSERT_EQ(queue.try_push(costing(20, 20)), job_queue::push_result::full);
    ASSERT_TRUE(ticket->try_finish(job_phase::cancelled));
    EXPECT_EQ(queue.try_push(costing(20, 20)), job_queue::push_result::queued);
    EXPECT_DOUBLE_EQ(queue.queued_cost_ms(), 20);
    EXPECT_EQ(queue.queued_bytes(), 20U);
}

} // namespace
} // namespace halfway::server
