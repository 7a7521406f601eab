#include "endpoints/endpoints.hpp"

#include <halfway/server/jobs/job_store.hpp>
#include <halfway/server/jobs/redis_job_fields.hpp>

#include <gtest/gtest.h>

#include <map>

// A job's GET /v1/jobs/{id} reads the same whether this process keeps the job (job_store) or
// the shared store does (the fields Redis holds, read back by redis_jobs::decode_view).
namespace halfway::server {
namespace {

using clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

constexpr std::string_view job_id = "0123456789abcdef0123456789abcdef";
const auto t0 = clock::now();

// The spellings on the wire, written out here rather than read from job_phase_table: `api` is
// docs/protocol.md's, `stored` what the Lua scripts write and test (jobs/redis_scripts/).
struct spelling {
    job_phase phase;
    std::string_view api;
    std::string_view stored;
};
constexpr spelling spellings[] = {
    {job_phase::queued, "queued", "queued"},
    {job_phase::running, "running", "running"},
    {job_phase::done, "done", "done"},
    {job_phase::failed, "failed", "failed"},
    {job_phase::cancelled, "cancelled", "cancelled"},
    {job_phase::deadline_exceeded, "failed", "deadline_exceeded"},
};

// What a worker hands back for a job that ends in `phase` (done, failed or deadline_exceeded).
job_outcome outcome_for(job_phase phase) {
    job_outcome outcome;
    outcome.queue_ms = 2.5;
    outcome.render_ms = 40;
    outcome.encode_ms = 3;
    outcome.tessellation = "sphere 64x32";
    outcome.shading_error = "0.002";
    if (phase == job_phase::done) {
        outcome.bytes = {0x89, 'P', 'N', 'G'};
    } else if (phase == job_phase::failed) {
        outcome.error = protocol::error_code::render_failed;
        outcome.detail = "the GL context was lost";
    } else {
        outcome.error = protocol::error_code::deadline_exceeded;
        outcome.detail = "the render was stopped past its deadline of 50 ms";
    }
    return outcome;
}

// The job as this process's store answers GET once the job is in `phase`.
job_store::job_view local_view(job_phase phase) {
    metrics_registry metrics;
    job_store store({.retention = 60s, .bytes = 1 << 20}, metrics);
    auto ticket = std::make_shared<job_ticket>(t0 + 1h);
    const auto id = store.add(ticket, renderer::image_format::png, "\"e\"", t0);
    if (phase != job_phase::queued && phase != job_phase::cancelled) {
        EXPECT_TRUE(ticket->try_start());
    }
    if (phase == job_phase::cancelled) {
        EXPECT_EQ(store.remove(id, t0), job_store::delete_result::cancelled);
    } else if (is_final(phase)) {
        EXPECT_TRUE(ticket->try_finish(phase));
        store.finish(id, outcome_for(phase), t0);
    }
    auto view = store.find(id, t0);
    EXPECT_TRUE(view);
    return view.value_or(job_store::job_view{});
}

// The job a record holding `record` decodes to, read as GET reads it (view_fields order).
job_store::job_view read_back(const std::map<std::string, std::string>& record, bool with_image) {
    std::vector<std::optional<std::string>> values;
    for (const auto field : redis_jobs::view_fields(with_image)) {
        const auto found = record.find(std::string(field));
        values.push_back(found == record.end() ? std::nullopt : std::optional(found->second));
    }
    return redis_jobs::decode_view(std::string(job_id), values);
}

// The job as the shared store answers GET once the job is in `phase`: the record's fields as
// POST, the start script, the cancel script or the finish script leave them.
job_store::job_view shared_view(const spelling& names) {
    std::map<std::string, std::string> record{
        {"status", std::string(names.stored)}, {"format", "png"}, {"etag", "\"e\""}};
    if (is_final(names.phase) && names.phase != job_phase::cancelled) {
        for (auto& [name, value] :
             redis_jobs::finished_fields(names.phase, outcome_for(names.phase))) {
            record[name] = std::move(value);
        }
        EXPECT_EQ(record["status"], names.stored);
    }
    return read_back(record, true);
}

TEST(JobStatus, ReadsTheSameThroughTheLocalStoreAndThroughRedis) {
    for (const auto& names : spellings) {
        SCOPED_TRACE(std::string(names.stored));
        const auto local = local_view(names.phase);
        const auto shared = shared_view(names);
        EXPECT_EQ(local.phase, names.phase);
        EXPECT_EQ(shared.phase, names.phase);
        const auto local_status = endpoints::job_status_document(job_id, local);
        EXPECT_EQ(local_status, endpoints::job_status_document(job_id, shared));
        EXPECT_EQ(local_status["status"], names.api);
    }
}

// A deadline decided while the job waits: by the store's read here, by a script in Redis
// (the prelude's deadline_fields).
TEST(JobStatus, ADeadlinePassedWhileQueuedReadsTheSameThroughBoth) {
    metrics_registry metrics;
    job_store store({.retention = 60s, .bytes = 1 << 20}, metrics);
    const auto id = store.add(std::make_shared<job_ticket>(t0 + 10ms), renderer::image_format::png,
                              "\"e\"", t0);
    const auto local = store.find(id, t0 + 20ms);
    ASSERT_TRUE(local);

    const std::map<std::string, std::string> record{
        {"status", "deadline_exceeded"},
        {"format", "png"},
        {"etag", "\"e\""},
        {"error", "deadline_exceeded"},
        {"detail", "the job did not finish within its deadline"}};
    const auto shared = read_back(record, false);
    EXPECT_EQ(endpoints::job_status_document(job_id, *local),
              endpoints::job_status_document(job_id, shared));
    EXPECT_EQ(endpoints::job_status_document(job_id, shared)["status"], "failed");
}

} // namespace
} // namespace halfway::server
