#include <halfway/server/jobs/job_ticket.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

namespace halfway::server {
namespace {

const auto far_deadline = std::chrono::steady_clock::now() + std::chrono::hours(1);

TEST(JobTicket, StartsQueuedAndRunsOnce) {
    job_ticket ticket(far_deadline);
    EXPECT_EQ(ticket.phase(), job_phase::queued);
    EXPECT_TRUE(ticket.try_start());
    EXPECT_EQ(ticket.phase(), job_phase::running);
    EXPECT_FALSE(ticket.try_start());
}

TEST(JobTicket, TheFirstEndWinsAndStays) {
    job_ticket ticket(far_deadline);
    ASSERT_TRUE(ticket.try_start());
    EXPECT_TRUE(ticket.try_finish(job_phase::cancelled));
    EXPECT_FALSE(ticket.try_finish(job_phase::done));
    EXPECT_FALSE(ticket.try_finish(job_phase::deadline_exceeded));
    EXPECT_EQ(ticket.phase(), job_phase::cancelled);
}

TEST(JobTicket, AJobEndedWhileQueuedNeverStarts) {
    job_ticket ticket(far_deadline);
    ASSERT_TRUE(ticket.try_finish(job_phase::deadline_exceeded));
    EXPECT_FALSE(ticket.try_start());
    EXPECT_EQ(ticket.phase(), job_phase::deadline_exceeded);
}

TEST(JobTicket, ExactlyOneOfManyRacingEndersWins) {
    for (int round = 0; round < 200; ++round) {
        job_ticket ticket(far_deadline);
        std::atomic<int> winners{0};
        std::vector<std::thread> threads;
        const job_phase ends[] = {job_phase::done, job_phase::cancelled,
                                  job_phase::deadline_exceeded, job_phase::failed};
        for (const auto end : ends) {
            threads.emplace_back([&, end] { winners += ticket.try_finish(end) ? 1 : 0; });
        }
        for (auto& thread : threads) {
            thread.join();
        }
        ASSERT_EQ(winners.load(), 1);
        ASSERT_TRUE(is_final(ticket.phase()));
    }
}

TEST(JobTicket, StatusNamesAreTheProtocols) {
    EXPECT_EQ(status_name(job_phase::queued), "queued");
    EXPECT_EQ(status_name(job_phase::running), "running");
    EXPECT_EQ(status_name(job_phase::done), "done");
    EXPECT_EQ(status_name(job_phase::failed), "failed");
    EXPECT_EQ(status_name(job_phase::deadline_exceeded), "failed");
    EXPECT_EQ(status_name(job_phase::cancelled), "cancelled");
}

} // namespace
} // namespace halfway::server
