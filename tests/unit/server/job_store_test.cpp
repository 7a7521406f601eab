#include <halfway/server/jobs/job_store.hpp>

#include <gtest/gtest.h>

#include <set>

namespace halfway::server {
namespace {

using clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

const auto t0 = clock::now();

std::shared_ptr<job_ticket> ticket_due_in(clock::duration budget = 1h) {
    return std::make_shared<job_ticket>(t0 + budget);
}

job_outcome image_of(std::size_t bytes) {
    job_outcome outcome;
    outcome.bytes.assign(bytes, 0x5a);
    outcome.queue_ms = 1.5;
    outcome.render_ms = 20;
    outcome.encode_ms = 3;
    return outcome;
}

bool has_sample(const metrics_registry& metrics, const std::string& line) {
    return metrics.exposition({}).find(line + "\n") != std::string::npos;
}

// Ends a job the way a worker does: it wins the ticket, then hands in the outcome.
void run_to_end(job_store& store, const std::string& id, job_ticket& ticket, job_outcome outcome,
                clock::time_point at) {
    ASSERT_TRUE(ticket.try_start());
    ASSERT_TRUE(ticket.try_finish(outcome.error ? job_phase::failed : job_phase::done));
    store.finish(id, std::move(outcome), at);
}

TEST(JobStore, FollowsAJobFromQueuedToDone) {
    metrics_registry metrics;
    job_store store({.retention = 60s, .bytes = 1 << 20}, metrics);
    auto ticket = ticket_due_in();
    const auto id = store.add(ticket, renderer::image_format::png, "\"tag\"", t0);
    auto view = store.find(id, t0);
    ASSERT_TRUE(view);
    EXPECT_EQ(view->phase, job_phase::queued);
    EXPECT_FALSE(view->queue_ms);
    EXPECT_FALSE(view->image);

    ASSERT_TRUE(ticket->try_start());
    EXPECT_EQ(store.find(id, t0)->phase, job_phase::running);
    // The worker has won the ticket but not handed in the result yet: still running.
    ASSERT_TRUE(ticket->try_finish(job_phase::done));
    EXPECT_EQ(store.find(id, t0)->phase, job_phase::running);

    store.finish(id, image_of(1000), t0 + 1s);
    view = store.find(id, t0 + 1s);
    ASSERT_TRUE(view);
    EXPECT_EQ(view->phase, job_phase::done);
    ASSERT_TRUE(view->image);
    EXPECT_EQ(view->image->size(), 1000u);
    EXPECT_EQ(view->etag, "\"tag\"");
    EXPECT_EQ(view->render_ms, 20);
    EXPECT_EQ(view->encode_ms, 3);
    EXPECT_EQ(view->queue_ms, 1.5);
    EXPECT_FALSE(view->error);
    EXPECT_EQ(store.bytes(t0 + 1s), 1000 + job_store::record_overhead_bytes);
}

TEST(JobStore, KeepsAResultForTheRetentionTimeHoweverOftenItIsRead) {
    metrics_registry metrics;
    job_store store({.retention = 10s, .bytes = 1 << 20}, metrics);
    auto ticket = ticket_due_in();
    const auto id = store.add(ticket, renderer::image_format::png, "", t0);
    run_to_end(store, id, *ticket, image_of(10), t0 + 1s);
    for (int second = 1; second < 11; ++second) {
        ASSERT_TRUE(store.find(id, t0 + std::chrono::seconds(second))) << second;
    }
    EXPECT_FALSE(store.find(id, t0 + 11s));
    EXPECT_EQ(store.size(t0 + 11s), 0u);
    EXPECT_EQ(store.bytes(t0 + 11s), 0u);
}

TEST(JobStore, OverTheByteBudgetTheLeastRecentlyReadGoFirst) {
    metrics_registry metrics;
    const std::uint64_t each = 100 + job_store::record_overhead_bytes;
    job_store store({.retention = 60s, .bytes = 3 * each}, metrics);
    std::vector<std::string> ids;
    for (int i = 0; i < 3; ++i) {
        auto ticket = ticket_due_in();
        ids.push_back(store.add(ticket, renderer::image_format::png, "", t0));
        run_to_end(store, ids.back(), *ticket, image_of(100), t0 + std::chrono::seconds(i));
    }
    EXPECT_EQ(store.bytes(t0 + 3s), 3 * each);
    ASSERT_TRUE(store.find(ids[0], t0 + 3s)); // the oldest is now the most recently read
    auto ticket = ticket_due_in();
    const auto fourth = store.add(ticket, renderer::image_format::png, "", t0 + 4s);
    run_to_end(store, fourth, *ticket, image_of(100), t0 + 4s);
    EXPECT_TRUE(store.find(ids[0], t0 + 4s));
    EXPECT_FALSE(store.find(ids[1], t0 + 4s)) << "least recently read: evicted";
    EXPECT_TRUE(store.find(ids[2], t0 + 4s));
    EXPECT_TRUE(store.find(fourth, t0 + 4s));
    EXPECT_EQ(store.bytes(t0 + 4s), 3 * each);
}

TEST(JobStore, AnImageLargerThanTheWholeBudgetFailsWithTooLarge) {
    metrics_registry metrics;
    job_store store({.retention = 60s, .bytes = 4096}, metrics);
    auto small_ticket = ticket_due_in();
    const auto small = store.add(small_ticket, renderer::image_format::png, "", t0);
    run_to_end(store, small, *small_ticket, image_of(100), t0);
    auto ticket = ticket_due_in();
    const auto id = store.add(ticket, renderer::image_format::png, "", t0);
    run_to_end(store, id, *ticket, image_of(5000), t0);
    const auto view = store.find(id, t0);
    ASSERT_TRUE(view);
    EXPECT_EQ(view->phase, job_phase::failed);
    EXPECT_EQ(view->error, protocol::error_code::too_large);
    EXPECT_NE(view->detail.find("result_retention_bytes = 4096"), std::string::npos);
    EXPECT_FALSE(view->image);
    EXPECT_TRUE(store.find(small, t0)) << "the refused image evicted nothing";
    EXPECT_LE(store.bytes(t0), 4096u);
}

TEST(JobStore, DeleteCancelsALiveJobThenRemovesIt) {
    metrics_registry metrics;
    job_store store({.retention = 60s, .bytes = 1 << 20}, metrics);
    auto ticket = ticket_due_in();
    const auto id = store.add(ticket, renderer::image_format::png, "", t0);
    EXPECT_EQ(store.remove(id, t0), job_store::delete_result::cancelled);
    EXPECT_EQ(ticket->phase(), job_phase::cancelled) << "the worker will skip it";
    EXPECT_FALSE(ticket->try_start());
    EXPECT_EQ(store.find(id, t0)->phase, job_phase::cancelled);
    EXPECT_TRUE(has_sample(metrics, "halfway_jobs_cancelled_total{reason=\"delete\"} 1"));
    EXPECT_EQ(store.remove(id, t0), job_store::delete_result::removed);
    EXPECT_FALSE(store.find(id, t0));
    EXPECT_EQ(store.remove(id, t0), job_store::delete_result::not_found);
    EXPECT_EQ(store.remove("nope", t0), job_store::delete_result::not_found);
}

TEST(JobStore, DeleteThatLosesTheRaceToTheWorkerRemovesTheRecord) {
    metrics_registry metrics;
    job_store store({.retention = 60s, .bytes = 1 << 20}, metrics);
    auto ticket = ticket_due_in();
    const auto id = store.add(ticket, renderer::image_format::png, "", t0);
    ASSERT_TRUE(ticket->try_start());
    ASSERT_TRUE(ticket->try_finish(job_phase::done)); // the worker won, its finish() is late
    EXPECT_EQ(store.remove(id, t0), job_store::delete_result::removed);
    store.finish(id, image_of(100), t0);
    EXPECT_FALSE(store.find(id, t0));
    EXPECT_EQ(store.bytes(t0), 0u);
    EXPECT_TRUE(has_sample(metrics, "halfway_jobs_cancelled_total{reason=\"delete\"} 0"));
}

TEST(JobStore, ALiveJobReadPastItsDeadlineHasFailed) {
    metrics_registry metrics;
    job_store store({.retention = 60s, .bytes = 1 << 20}, metrics);
    auto ticket = ticket_due_in(2s);
    const auto id = store.add(ticket, renderer::image_format::png, "", t0);
    EXPECT_EQ(store.find(id, t0 + 1s)->phase, job_phase::queued);
    const auto view = store.find(id, t0 + 2s);
    ASSERT_TRUE(view);
    EXPECT_EQ(view->phase, job_phase::deadline_exceeded);
    EXPECT_EQ(status_name(view->phase), "failed");
    EXPECT_EQ(view->error, protocol::error_code::deadline_exceeded);
    EXPECT_EQ(ticket->phase(), job_phase::deadline_exceeded) << "the worker will not render it";
    EXPECT_TRUE(has_sample(metrics, "halfway_jobs_total{status=\"deadline_exceeded\"} 1"));
}

TEST(JobStore, AFailedJobKeepsItsErrorAndQueueTimeOnly) {
    metrics_registry metrics;
    job_store store({.retention = 60s, .bytes = 1 << 20}, metrics);
    auto ticket = ticket_due_in();
    const auto id = store.add(ticket, renderer::image_format::exr, "", t0);
    job_outcome failure;
    failure.queue_ms = 4;
    failure.render_ms = 2;
    failure.error = protocol::error_code::render_failed;
    failure.detail = "out of memory";
    run_to_end(store, id, *ticket, failure, t0);
    const auto view = store.find(id, t0);
    ASSERT_TRUE(view);
    EXPECT_EQ(view->phase, job_phase::failed);
    EXPECT_EQ(view->error, protocol::error_code::render_failed);
    EXPECT_EQ(view->detail, "out of memory");
    EXPECT_EQ(view->queue_ms, 4);
    EXPECT_FALSE(view->render_ms);
    EXPECT_EQ(view->format, renderer::image_format::exr);
    EXPECT_EQ(store.bytes(t0), job_store::record_overhead_bytes + failure.detail.size());
}

TEST(JobStore, IdsAre128RandomBitsInHex) {
    metrics_registry metrics;
    job_store store({}, metrics);
    std::set<std::string> ids;
    for (int i = 0; i < 1000; ++i) {
        const auto id = store.add(ticket_due_in(), renderer::image_format::png, "", t0);
        ASSERT_EQ(id.size(), 32u);
        ASSERT_EQ(id.find_first_not_of("0123456789abcdef"), std::string::npos) << id;
        ids.insert(id);
    }
    EXPECT_EQ(ids.size(), 1000u);
    const auto first = *ids.begin();
    store.forget(first);
    EXPECT_FALSE(store.find(first, t0));
    EXPECT_EQ(store.size(t0), 999u);
}

} // namespace
} // namespace halfway::server
