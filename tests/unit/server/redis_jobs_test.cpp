#include <halfway/server/jobs/redis_client.hpp>
#include <halfway/server/jobs/redis_job_fields.hpp>

#include <gtest/gtest.h>

#include <map>
#include <set>

namespace halfway::server {
namespace {

// A record's view fields as the finish script leaves them, read back in view_fields order.
std::vector<std::optional<std::string>>
read_back(const std::vector<std::pair<std::string, std::string>>& written,
          std::map<std::string, std::string> also, bool with_image) {
    for (const auto& [name, value] : written) {
        also[name] = value;
    }
    std::vector<std::optional<std::string>> values;
    for (const auto field : redis_jobs::view_fields(with_image)) {
        const auto found = also.find(std::string(field));
        values.push_back(found == also.end() ? std::nullopt : std::optional(found->second));
    }
    return values;
}

TEST(RedisUrl, ReadsHostPortDatabaseAndPassword) {
    const auto plain = parse_redis_url("redis://127.0.0.1:6390/2");
    ASSERT_TRUE(plain.endpoint) << plain.error;
    EXPECT_EQ(plain.endpoint->host, "127.0.0.1");
    EXPECT_EQ(plain.endpoint->port, 6390);
    EXPECT_EQ(plain.endpoint->database, 2u);
    EXPECT_EQ(plain.endpoint->display(), "redis://127.0.0.1:6390/2");

    const auto defaults = parse_redis_url("redis://cache.internal");
    ASSERT_TRUE(defaults.endpoint) << defaults.error;
    EXPECT_EQ(defaults.endpoint->port, 6379);
    EXPECT_EQ(defaults.endpoint->database, 0u);

    const auto secret = parse_redis_url("redis://renderer:s3cret@[::1]:7000/0");
    ASSERT_TRUE(secret.endpoint) << secret.error;
    EXPECT_EQ(secret.endpoint->host, "::1");
    EXPECT_EQ(secret.endpoint->port, 7000);
    EXPECT_EQ(secret.endpoint->user, "renderer");
    EXPECT_EQ(secret.endpoint->password, "s3cret");
    // Logs, /readyz and /v1/info never show the password.
    EXPECT_EQ(secret.endpoint->display(), "redis://renderer:***@[::1]:7000/0");
}

TEST(RedisUrl, RefusesWhatItCannotUseWithAReason) {
    const std::pair<const char*, const char*> bad[] = {
        {"http://127.0.0.1:6379", "must start with redis://"},
        {"rediss://127.0.0.1:6379", "must start with redis://"},
        {"127.0.0.1:6379", "must start with redis://"},
        {"redis://", "the host is missing"},
        {"redis://:6379", "the host is missing"},
        {"redis://host:", "the port after ':' is missing"},
        {"redis://host:0", "the port must be a number from 1 to 65535, got '0'"},
        {"redis://host:65536", "the port must be a number from 1 to 65535"},
        {"redis://host:63x9", "got '63x9'"},
        {"redis://host:6379/x", "the database after '/' must be a number from 0, got 'x'"},
        {"redis://host:6379/1/2", "got '1/2'"},
        {"redis://user@host", "must hold a password"},
        {"redis://[::1:6379", "closing ']'"},
    };
    for (const auto& [url, reason] : bad) {
        const auto parsed = parse_redis_url(url);
        EXPECT_FALSE(parsed.endpoint) << url;
        EXPECT_NE(parsed.error.find(reason), std::string::npos) << url << ": " << parsed.error;
        EXPECT_NE(parsed.error.find(url), std::string::npos) << "the error names the URL";
    }
}

TEST(RedisJobKeys, AreNamespacedByPrefixAndTakeOnlyJobIds) {
    const redis_jobs::keys keys;
    EXPECT_EQ(keys.stream, "halfway:jobs");
    EXPECT_EQ(keys.group, "renderers");
    EXPECT_EQ(keys.stream_bytes, "halfway:jobs:bytes");
    EXPECT_EQ(keys.results, "halfway:results");
    EXPECT_EQ(keys.results_bytes, "halfway:results:bytes");
    EXPECT_EQ(keys.charges, "halfway:results:charges");
    EXPECT_EQ(keys.job("0123456789abcdef0123456789abcdef"),
              "halfway:job:0123456789abcdef0123456789abcdef");
    const redis_jobs::keys other("staging");
    EXPECT_EQ(other.stream, "staging:jobs");
    EXPECT_EQ(other.job("x"), "staging:job:x");

    EXPECT_TRUE(redis_jobs::is_job_id("0123456789abcdef0123456789abcdef"));
    EXPECT_FALSE(redis_jobs::is_job_id("0123456789ABCDEF0123456789abcdef"));
    EXPECT_FALSE(redis_jobs::is_job_id("0123456789abcdef0123456789abcde"));
    EXPECT_FALSE(redis_jobs::is_job_id("0123456789abcdef0123456789abcdef0"));
    EXPECT_FALSE(redis_jobs::is_job_id("results:bytes"));
    EXPECT_FALSE(redis_jobs::is_job_id("0123456789abcdef:123456789abcdef"));
}

TEST(RedisJobRecord, StatusFieldsRoundTripEveryPhase) {
    std::set<std::string_view> names;
    for (const auto phase :
         {job_phase::queued, job_phase::running, job_phase::done, job_phase::failed,
          job_phase::cancelled, job_phase::deadline_exceeded}) {
        const auto name = redis_jobs::status_field(phase);
        EXPECT_TRUE(names.insert(name).second) << name;
        EXPECT_EQ(redis_jobs::phase_from_status_field(name), phase);
    }
    EXPECT_FALSE(redis_jobs::phase_from_status_field("finished"));
    EXPECT_FALSE(redis_jobs::phase_from_status_field(""));
}

TEST(RedisJobRecord, ADoneJobReadsBackAsTheInProcessStoreShowsIt) {
    job_outcome outcome;
    outcome.bytes = {0x89, 'P', 'N', 'G', 0, 0xff};
    outcome.queue_ms = 1.25;
    outcome.render_ms = 20.5;
    outcome.encode_ms = 3;
    outcome.tessellation = "slices=64 stacks=32";
    const auto written = redis_jobs::finished_fields(job_phase::done, outcome);
    const auto values =
        read_back(written, {{"format", "exr"}, {"etag", "\"abc\""}}, /*with_image=*/true);
    const auto view = redis_jobs::decode_view("0123456789abcdef0123456789abcdef", values);
    EXPECT_EQ(view.phase, job_phase::done);
    EXPECT_EQ(view.format, renderer::image_format::exr);
    EXPECT_EQ(view.etag, "\"abc\"");
    EXPECT_EQ(view.queue_ms, 1.25);
    EXPECT_EQ(view.render_ms, 20.5);
    EXPECT_EQ(view.encode_ms, 3);
    EXPECT_FALSE(view.error);
    EXPECT_EQ(view.tessellation, "slices=64 stacks=32");
    ASSERT_TRUE(view.image);
    EXPECT_EQ(*view.image, std::string("\x89PNG\0\xff", 6)) << "image bytes are binary-safe";

    // The status read leaves the image out.
    const auto status = redis_jobs::decode_view(
        "0123456789abcdef0123456789abcdef",
        read_back(written, {{"format", "png"}, {"etag", "\"abc\""}}, false));
    EXPECT_EQ(status.phase, job_phase::done);
    EXPECT_FALSE(status.image);
}

TEST(RedisJobRecord, AFailedJobKeepsItsErrorAndNoRenderTimings) {
    job_outcome outcome;
    outcome.error = protocol::error_code::deadline_exceeded;
    outcome.detail = "the render was stopped past its deadline of 50 ms";
    outcome.queue_ms = 4;
    outcome.render_ms = 99; // not shown for a job that is not done, as job_store does
    const auto written = redis_jobs::finished_fields(job_phase::deadline_exceeded, outcome);
    for (const auto& [name, value] : written) {
        EXPECT_NE(name, "image");
        EXPECT_NE(name, "render_ms");
    }
    const auto view =
        redis_jobs::decode_view("0123456789abcdef0123456789abcdef",
                                read_back(written, {{"format", "png"}, {"etag", "\"e\""}}, true));
    EXPECT_EQ(view.phase, job_phase::deadline_exceeded);
    EXPECT_EQ(status_name(view.phase), "failed");
    EXPECT_EQ(view.error, protocol::error_code::deadline_exceeded);
    EXPECT_EQ(view.detail, outcome.detail);
    EXPECT_EQ(view.queue_ms, 4);
    EXPECT_FALSE(view.render_ms);
    EXPECT_FALSE(view.image);
}

TEST(RedisJobRecord, AQueuedRecordHasNoTimings) {
    const auto view = redis_jobs::decode_view(
        "0123456789abcdef0123456789abcdef",
        read_back({}, {{"status", "queued"}, {"format", "tiff"}, {"etag", "\"q\""}}, false));
    EXPECT_EQ(view.phase, job_phase::queued);
    EXPECT_EQ(view.format, renderer::image_format::tiff);
    EXPECT_FALSE(view.queue_ms);
    EXPECT_FALSE(view.error);
}

TEST(RedisJobRecord, ARecordThisCodeDidNotWriteIsAnErrorNotACrash) {
    const std::string id = "0123456789abcdef0123456789abcdef";
    const auto decode = [&](std::map<std::string, std::string> fields) {
        return redis_jobs::decode_view(id, read_back({}, std::move(fields), true));
    };
    EXPECT_THROW(decode({{"format", "png"}}), redis_error); // no status
    EXPECT_THROW(decode({{"status", "finished"}, {"format", "png"}}), redis_error);
    EXPECT_THROW(decode({{"status", "queued"}, {"format", "gif"}}), redis_error);
    EXPECT_THROW(decode({{"status", "failed"}, {"format", "png"}, {"error", "oops"}}), redis_error);
    EXPECT_THROW(decode({{"status", "failed"}, {"format", "png"}, {"queue_ms", "fast"}}),
                 redis_error);
    EXPECT_THROW(decode({{"status", "done"}, {"format", "png"}}), redis_error); // no image
    EXPECT_THROW(redis_jobs::decode_view(id, std::vector<std::optional<std::string>>(3)),
                 redis_error);
}

} // namespace
} // namespace halfway::server
