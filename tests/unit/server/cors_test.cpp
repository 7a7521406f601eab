// CORS (--cors-origin): which origins are accepted as flags, which answers get which headers,
// and the preflight's answer from a route's methods.

#include <halfway/server/http/cors.hpp>

#include <gtest/gtest.h>

namespace halfway::server {
namespace {

TEST(CorsOrigin, AcceptsOriginsAsBrowsersSendThemAndTheWildcard) {
    for (const char* good :
         {"*", "http://localhost:8000", "https://editor.example", "http://[::1]:3000"}) {
        EXPECT_EQ(check_cors_origin(good), "") << good;
    }
    for (const char* bad :
         {"", "editor.example", "ftp://editor.example", "http://", "https://a.example/",
          "https://a.example/path", "http://a.example?x", "**", "null"}) {
        EXPECT_NE(check_cors_origin(bad), "") << bad;
    }
}

response plain_answer() {
    return response{http::status::ok, 11};
}

TEST(CorsHeaders, NothingWithoutConfiguredOrigins) {
    auto answer = plain_answer();
    add_cors_headers({}, "http://a.example", answer);
    EXPECT_EQ(answer.find(http::field::vary), answer.end());
    EXPECT_EQ(answer.find(http::field::access_control_allow_origin), answer.end());
}

TEST(CorsHeaders, AListedOriginIsEchoedAnotherGetsOnlyVary) {
    const std::vector<std::string> allowed{"http://a.example", "http://b.example:81"};
    auto listed = plain_answer();
    add_cors_headers(allowed, "http://b.example:81", listed);
    EXPECT_EQ(listed[http::field::access_control_allow_origin], "http://b.example:81");
    EXPECT_EQ(listed[http::field::access_control_expose_headers], cors_exposed_headers);
    EXPECT_EQ(listed[http::field::vary], "Origin");

    auto other = plain_answer();
    add_cors_headers(allowed, "http://c.example", other);
    EXPECT_EQ(other.find(http::field::access_control_allow_origin), other.end());
    EXPECT_EQ(other[http::field::vary], "Origin");

    // Origins are compared exactly, as browsers serialise them.
    auto near_miss = plain_answer();
    add_cors_headers(allowed, "http://a.example:80", near_miss);
    EXPECT_EQ(near_miss.find(http::field::access_control_allow_origin), near_miss.end());

    auto none = plain_answer();
    add_cors_headers(allowed, "", none);
    EXPECT_EQ(none.find(http::field::access_control_allow_origin), none.end());
    EXPECT_EQ(none[http::field::vary], "Origin");
}

TEST(CorsHeaders, TheWildcardAllowsAnyOriginAndVaryIsAppended) {
    auto answer = plain_answer();
    answer.set(http::field::vary, "Accept");
    add_cors_headers({"*"}, "https://anything.example", answer);
    EXPECT_EQ(answer[http::field::access_control_allow_origin], "*");
    EXPECT_EQ(answer[http::field::vary], "Accept, Origin");
}

TEST(CorsPreflight, MethodsComeFromTheRoute) {
    const route image{
        {http::verb::get, http::verb::head}, "/v1/jobs/{id}/image", "/v1/jobs/{id}/image", {}};
    const auto answer = preflight_response(image, 11);
    EXPECT_EQ(answer.result(), http::status::no_content);
    EXPECT_EQ(answer[http::field::allow], "GET, HEAD, OPTIONS");
    EXPECT_EQ(answer[http::field::access_control_allow_methods], "GET, HEAD");
    EXPECT_EQ(answer[http::field::access_control_allow_headers], cors_allowed_headers);
    EXPECT_EQ(answer[http::field::access_control_max_age], cors_max_age_seconds);
}

} // namespace
} // namespace halfway::server
