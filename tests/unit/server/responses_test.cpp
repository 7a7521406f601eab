#include <halfway/server/http/responses.hpp>
#include <halfway/server/ops/clock.hpp>

#include <gtest/gtest.h>

namespace halfway::server {
namespace {

TEST(Responses, ServerTimingListsEachMetricWithThreeDecimals) {
    EXPECT_EQ(server_timing({{"cache", 0.25}}), "cache;dur=0.250");
    EXPECT_EQ(server_timing({{"queue", 1}, {"render", 5.1234}, {"encode", 0.0004}}),
              "queue;dur=1.000, render;dur=5.123, encode;dur=0.000");
}

TEST(Responses, AnImageCarriesItsTypeValidatorTimingTessellationAndPredictedError) {
    const auto answer = image_response({.bytes = "PNGDATA",
                                        .format = renderer::image_format::tiff,
                                        .etag = "\"sha256:ab;tiff;halfway-0\"",
                                        .timing = "render;dur=1.000",
                                        .tessellation = "objects/0=8x4",
                                        .shading_error = "max=0.81, rms=0.2"},
                                       11);
    EXPECT_EQ(answer.result(), http::status::ok);
    EXPECT_EQ(answer[http::field::content_type], "image/tiff");
    EXPECT_EQ(answer[http::field::etag], "\"sha256:ab;tiff;halfway-0\"");
    EXPECT_EQ(answer["Server-Timing"], "render;dur=1.000");
    EXPECT_EQ(answer[tessellation_header], "objects/0=8x4");
    EXPECT_EQ(answer[shading_error_header], "max=0.81, rms=0.2");
    EXPECT_EQ(answer.body(), "PNGDATA");
    EXPECT_EQ(answer[http::field::content_length], "7");
    const auto fixed = image_response({.bytes = "x",
                                       .format = renderer::image_format::png,
                                       .etag = "\"e\"",
                                       .timing = "t",
                                       .tessellation = {},
                                       .shading_error = "unknown"},
                                      11);
    EXPECT_EQ(fixed[http::field::content_type], "image/png");
    EXPECT_TRUE(fixed[tessellation_header].empty()) << "no header when nothing was automatic";
    EXPECT_EQ(fixed[shading_error_header], "unknown");
}

TEST(Responses, NotModifiedRepeatsTheTagWithoutABody) {
    const auto answer = not_modified_response("\"e\"", 11);
    EXPECT_EQ(answer.result(), http::status::not_modified);
    EXPECT_EQ(answer[http::field::etag], "\"e\"");
    EXPECT_TRUE(answer.body().empty());
}

TEST(Responses, QueueRefusalSaysWhyAndWhenToRetry) {
    const auto full = queue_refused_response(false, 64, 11);
    EXPECT_EQ(full.result(), http::status::service_unavailable);
    EXPECT_EQ(full[http::field::retry_after], "1");
    EXPECT_NE(full.body().find("queue is full (64 jobs waiting)"), std::string::npos);
    EXPECT_NE(full.body().find("\"code\":\"queue_full\""), std::string::npos);
    const auto draining = queue_refused_response(true, 64, 11);
    EXPECT_NE(draining.body().find("shutting down"), std::string::npos);
}

TEST(Responses, JsonAndTextAnswersAreSized) {
    const auto json = json_response(http::status::accepted, {{"id", "x"}}, 11);
    EXPECT_EQ(json.result(), http::status::accepted);
    EXPECT_EQ(json[http::field::content_type], "application/json");
    EXPECT_EQ(json.body(), "{\"id\":\"x\"}");
    EXPECT_EQ(json[http::field::content_length], std::to_string(json.body().size()));
    const auto text = text_response("abc", "text/plain", 10);
    EXPECT_EQ(text.version(), 10u);
    EXPECT_EQ(text[http::field::content_length], "3");
}

TEST(Responses, ElapsedTimeGrows) {
    const auto start = std::chrono::steady_clock::now() - std::chrono::milliseconds(50);
    EXPECT_GE(milliseconds_since(start), 50.0);
    EXPECT_EQ(format_ms(1.23456), "1.235");
}

} // namespace
} // namespace halfway::server
