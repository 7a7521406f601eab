// parse_probe_url: the URLs `halfwayd --probe` accepts (a container HEALTHCHECK's), and the
// ones it refuses before connecting anywhere. The probe itself, against a live daemon, a
// closed port and a 503, is tested by tests/integration/check_container.py.

#include <halfway/server/daemon/probe.hpp>

#include <gtest/gtest.h>

#include <string>
#include <string_view>

namespace halfway::server {
namespace {

probe_target parsed(std::string_view url) {
    std::string error;
    const auto target = parse_probe_url(url, error);
    EXPECT_TRUE(target.has_value()) << url << ": " << error;
    return target.value_or(probe_target{});
}

TEST(ProbeUrl, HostPortAndPath) {
    const auto readyz = parsed("http://127.0.0.1:8080/readyz");
    EXPECT_EQ(readyz.host, "127.0.0.1");
    EXPECT_EQ(readyz.port, 8080);
    EXPECT_EQ(readyz.target, "/readyz");

    const auto bare = parsed("http://localhost");
    EXPECT_EQ(bare.host, "localhost");
    EXPECT_EQ(bare.port, 80);
    EXPECT_EQ(bare.target, "/");

    EXPECT_EQ(parsed("http://h:1/a/b?x=1&y=2").target, "/a/b?x=1&y=2");
    EXPECT_EQ(parsed("http://h:65535?x").target, "/?x");
    EXPECT_EQ(parsed("http://h:65535?x").port, 65535);
}

TEST(ProbeUrl, Ipv6LiteralLosesItsBrackets) {
    const auto loopback = parsed("http://[::1]:9000/healthz");
    EXPECT_EQ(loopback.host, "::1");
    EXPECT_EQ(loopback.port, 9000);
    EXPECT_EQ(loopback.target, "/healthz");
    EXPECT_EQ(parsed("http://[::1]").port, 80);
}

TEST(ProbeUrl, RefusesWhatItCannotProbe) {
    for (const std::string_view url :
         {"", "https://127.0.0.1/readyz", "127.0.0.1:8080/readyz", "http://", "http://:8080/",
          "http://h:0/", "http://h:65536/", "http://h:/", "http://h:80x/", "http://h:-1/",
          "http://user@h/", "http://h/#top", "http://h/a b", "http://h/\n", "http://[::1/",
          "http://[::1]x/", "http://[::1]:/"}) {
        std::string error;
        EXPECT_FALSE(parse_probe_url(url, error).has_value()) << url;
        EXPECT_FALSE(error.empty()) << url;
    }
}

} // namespace
} // namespace halfway::server
