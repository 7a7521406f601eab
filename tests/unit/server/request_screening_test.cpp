// The daemon's request_handler::screen: which request headers with a body the transport reads
// the body of (and sends 100 Continue for), and the answer given at once to the others.

#include <halfway/server/endpoints/halfway_routes.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace halfway::server {
namespace {

class RequestScreening : public ::testing::Test {
protected:
    // The state is made, not started: no worker thread, no GL context.
    std::shared_ptr<const request_handler> handler =
        make_request_handler(std::make_shared<app_state>(server_config{}));

    std::optional<request_handler::refusal> screen(http::verb method, std::string_view target,
                                                   std::string_view content_type) const {
        http_request headers{method, target, 11};
        headers.set(http::field::host, "x");
        if (!content_type.empty()) {
            headers.set(http::field::content_type, content_type);
        }
        headers.set(http::field::content_length, "10");
        return handler->screen(headers);
    }

    static std::string code_of(const response& answer) {
        return nlohmann::json::parse(answer.body()).at("code").get<std::string>();
    }
};

TEST_F(RequestScreening, PostRoutesTakeJsonBodies) {
    EXPECT_FALSE(screen(http::verb::post, "/v1/render", "application/json"));
    EXPECT_FALSE(screen(http::verb::post, "/v1/jobs?x=1", "application/json; charset=utf-8"));
}

TEST_F(RequestScreening, AnythingElseIsAnsweredFromTheHeaders) {
    const auto media = screen(http::verb::post, "/v1/render", "text/plain");
    ASSERT_TRUE(media);
    EXPECT_EQ(media->answer.result_int(), 415u);
    EXPECT_EQ(code_of(media->answer), "unsupported_media_type");
    EXPECT_EQ(media->route, "/v1/render");
    EXPECT_TRUE(screen(http::verb::post, "/v1/jobs", ""));

    const auto method = screen(http::verb::put, "/v1/render", "application/json");
    ASSERT_TRUE(method);
    EXPECT_EQ(method->answer.result_int(), 405u);
    EXPECT_EQ(method->answer[http::field::allow], "POST");
    const auto on_job = screen(http::verb::post, "/v1/jobs/0123", "application/json");
    ASSERT_TRUE(on_job);
    EXPECT_EQ(on_job->answer.result_int(), 405u);
    EXPECT_EQ(on_job->answer[http::field::allow], "GET, HEAD, DELETE");
    EXPECT_EQ(on_job->route, "/v1/jobs/{id}");

    const auto unknown = screen(http::verb::post, "/v1/nothing", "application/json");
    ASSERT_TRUE(unknown);
    EXPECT_EQ(unknown->answer.result_int(), 404u);
    EXPECT_EQ(unknown->route, "other");

    // A route that takes no body: a GET or DELETE with one is refused, not read.
    const auto get = screen(http::verb::get, "/healthz", "application/json");
    ASSERT_TRUE(get);
    EXPECT_EQ(get->answer.result_int(), 400u);
    EXPECT_EQ(code_of(get->answer), "invalid_value");
    const auto remove = screen(http::verb::delete_, "/v1/jobs/0123", "");
    ASSERT_TRUE(remove);
    EXPECT_EQ(remove->answer.result_int(), 400u);
}

} // namespace
} // namespace halfway::server
