// The route table: pattern matching, dispatch, 405 with Allow, labels, and the table held to
// the OpenAPI document (the one list of routes, and the document that describes it).

#include "ops/embedded.hpp"

#include <halfway/protocol/error_code.hpp>
#include <halfway/server/endpoints/halfway_routes.hpp>
#include <halfway/server/http/route_table.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <map>
#include <set>

namespace halfway::server {
namespace {

// A connection that records what the route table does with one request.
class recording_connection : public connection {
public:
    net::io_context context;
    std::string route;
    std::optional<response> answer;

    net::any_io_executor executor() override { return context.get_executor(); }
    void label(std::uint64_t, std::string_view r) override { route = std::string(r); }
    void respond(std::uint64_t, response a, bool) override { answer = std::move(a); }
    void watch_for_disconnect(std::uint64_t, std::function<void()>) override {}
    void hold_until_written(std::uint64_t, std::shared_ptr<void>) override {}
    void log(std::uint64_t, std::string_view) override {}
};

struct probe {
    std::shared_ptr<recording_connection> on = std::make_shared<recording_connection>();
    http_request message;
    exchange_ptr request_for(http::verb method, std::string_view target) {
        message = http_request{method, target, 11};
        return std::make_shared<const exchange>(on, 1, message, "id",
                                                std::chrono::steady_clock::now());
    }
};

TEST(RoutePattern, LiteralsAndOneIdSegment) {
    route_parameters p;
    EXPECT_TRUE(match_pattern("/healthz", "/healthz", p));
    EXPECT_FALSE(match_pattern("/healthz", "/healthz/", p));
    EXPECT_FALSE(match_pattern("/healthz", "/health", p));
    EXPECT_FALSE(match_pattern("/healthz", "/", p));
    EXPECT_TRUE(match_pattern("/v1/jobs/{id}", "/v1/jobs/abc", p));
    EXPECT_EQ(p.id, "abc");
    EXPECT_FALSE(match_pattern("/v1/jobs/{id}", "/v1/jobs/", p));
    EXPECT_FALSE(match_pattern("/v1/jobs/{id}", "/v1/jobs", p));
    EXPECT_FALSE(match_pattern("/v1/jobs/{id}", "/v1/jobs/abc/", p));
    EXPECT_FALSE(match_pattern("/v1/jobs/{id}", "/v1/jobs/a/b", p));
    EXPECT_TRUE(match_pattern("/v1/jobs/{id}/image", "/v1/jobs/x1/image", p));
    EXPECT_EQ(p.id, "x1");
    EXPECT_FALSE(match_pattern("/v1/jobs/{id}/image", "/v1/jobs//image", p));
    EXPECT_FALSE(match_pattern("/v1/jobs/{id}/image", "/v1/jobs/x/image/more", p));
    EXPECT_FALSE(match_pattern("/v1/jobs/{id}/image", "v1/jobs/x/image", p));
}

TEST(RouteTable, DispatchesByPathThenMethod) {
    std::string called;
    route_table table({{{http::verb::get, http::verb::head},
                        "/a",
                        "/a",
                        [&](const exchange_ptr&, const route_parameters&) {
                            called = "a";
                        }},
                       {{http::verb::delete_},
                        "/b/{id}",
                        "/b/{id}",
                        [&](const exchange_ptr&, const route_parameters& p) {
                            called = "b " + std::string(p.id);
                        }}},
                      [&](const exchange_ptr& r, const route_parameters&) {
                          called = "fallback";
                          r->label("other");
                      });
    probe get_a;
    table.dispatch(get_a.request_for(http::verb::get, "/a?x=1"));
    EXPECT_EQ(called, "a");
    EXPECT_EQ(get_a.on->route, "/a");
    EXPECT_FALSE(get_a.on->answer) << "the handler answers, not the table";

    probe delete_b;
    table.dispatch(delete_b.request_for(http::verb::delete_, "/b/42"));
    EXPECT_EQ(called, "b 42");
    EXPECT_EQ(delete_b.on->route, "/b/{id}");

    probe post_a;
    called.clear();
    table.dispatch(post_a.request_for(http::verb::post, "/a"));
    EXPECT_EQ(called, "") << "a refused method reaches no handler";
    ASSERT_TRUE(post_a.on->answer);
    EXPECT_EQ(post_a.on->answer->result(), http::status::method_not_allowed);
    EXPECT_EQ((*post_a.on->answer)[http::field::allow], "GET, HEAD");
    EXPECT_EQ((*post_a.on->answer)[http::field::content_type], "application/problem+json");
    EXPECT_EQ(post_a.on->route, "/a") << "a 405 is counted under its route";

    probe unknown;
    table.dispatch(unknown.request_for(http::verb::post, "/nowhere"));
    EXPECT_EQ(called, "fallback");
    EXPECT_EQ(unknown.on->route, "other");
}

TEST(RouteTable, UnknownPathsAre404WithoutStatic) {
    auto state = std::make_shared<app_state>(server_config{});
    const auto table = halfway_routes(state);
    probe unknown;
    table.dispatch(unknown.request_for(http::verb::get, "/index.html"));
    ASSERT_TRUE(unknown.on->answer);
    EXPECT_EQ(unknown.on->answer->result(), http::status::not_found);
    probe jobs_tail;
    table.dispatch(jobs_tail.request_for(http::verb::get, "/v1/jobs/a/b"));
    ASSERT_TRUE(jobs_tail.on->answer);
    EXPECT_EQ(jobs_tail.on->answer->result(), http::status::not_found);
}

TEST(RouteTable, EveryProblemTypeResolvesToItsPage) {
    auto state = std::make_shared<app_state>(server_config{});
    const auto table = halfway_routes(state);
    for (const auto& info : protocol::all_error_codes()) {
        probe page;
        table.dispatch(page.request_for(http::verb::get, "/errors/" + std::string(info.name)));
        ASSERT_TRUE(page.on->answer) << info.name;
        EXPECT_EQ(page.on->answer->result(), http::status::ok) << info.name;
        EXPECT_EQ((*page.on->answer)[http::field::content_type], "text/html; charset=utf-8");
        EXPECT_NE(page.on->answer->body().find(std::string(info.name)), std::string::npos);
        EXPECT_EQ(page.on->route, "/errors/{code}");
    }
    probe markdown;
    markdown.message = http_request{http::verb::get, "/errors/too_large", 11};
    markdown.message.set(http::field::accept, "text/markdown");
    table.dispatch(std::make_shared<const exchange>(markdown.on, 1, markdown.message, "id",
                                                    std::chrono::steady_clock::now()));
    ASSERT_TRUE(markdown.on->answer);
    EXPECT_EQ((*markdown.on->answer)[http::field::content_type], "text/markdown; charset=utf-8");
    EXPECT_EQ((*markdown.on->answer)[http::field::vary], "Accept");
    probe unknown;
    table.dispatch(unknown.request_for(http::verb::get, "/errors/no_such_code"));
    ASSERT_TRUE(unknown.on->answer);
    EXPECT_EQ(unknown.on->answer->result(), http::status::not_found);
    EXPECT_EQ((*unknown.on->answer)[http::field::content_type], "application/problem+json");
}

TEST(RouteTable, IsExactlyWhatTheOpenApiDocumentDescribes) {
    auto state = std::make_shared<app_state>(server_config{});
    const auto table = halfway_routes(state);
    const auto document = nlohmann::json::parse(openapi_json());
    std::map<std::string, std::set<std::string>> documented;
    for (const auto& [path, operations] : document.at("paths").items()) {
        for (const auto& [method, operation] : operations.items()) {
            std::string upper = method;
            std::transform(upper.begin(), upper.end(), upper.begin(), ::toupper);
            documented[path].insert(upper);
        }
    }
    std::map<std::string, std::set<std::string>> served;
    for (const auto& r : table.routes()) {
        for (const auto method : r.methods) {
            served[r.pattern].insert(std::string(http::to_string(method)));
        }
        EXPECT_EQ(r.label, r.pattern) << "an API route is counted under its own pattern";
    }
    EXPECT_EQ(served, documented);
}

} // namespace
} // namespace halfway::server
