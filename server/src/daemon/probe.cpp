#include <halfway/server/daemon/probe.hpp>
#include <halfway/server/daemon/server.hpp>
#include <halfway/server/http/http_client.hpp>

#include <algorithm>
#include <charconv>

namespace halfway::server {

namespace {

// /readyz and /healthz answers are a few hundred bytes; a probe of /metrics is still far
// below this. A larger answer is a malformed one for a probe.
constexpr std::uint64_t probe_body_limit = 1 << 20;
constexpr std::size_t probe_body_shown = 1024;

} // namespace

std::optional<probe_target> parse_probe_url(std::string_view url, std::string& error) {
    return parse_http_url(url, error);
}

int run_probe(const probe_target& target, std::chrono::milliseconds timeout, std::ostream& out,
              std::ostream& err) {
    const http_request_spec request{
        .method = "GET",
        .target = target.target,
        .headers = {{"User-Agent", std::string("halfwayd-probe/") + HALFWAY_VERSION}},
        .body = {}};
    const auto reply = call_http(target, request, timeout, probe_body_limit);
    if (!reply.answered) {
        err << "halfwayd --probe: " << reply.failure << "\n";
        return 1;
    }
    out << "HTTP " << reply.status << " " << reply.reason << "\n"
        << std::string_view(reply.body).substr(0, probe_body_shown);
    if (!reply.body.empty() && reply.body.back() != '\n') {
        out << "\n";
    }
    return reply.status >= 200 && reply.status < 300 ? 0 : 1;
}

int probe_command(std::span<const std::string> args, std::ostream& out, std::ostream& err) {
    std::optional<std::string> url;
    auto timeout = default_probe_timeout;
    const auto usage = [&](const std::string& why) {
        err << "halfwayd --probe: " << why << "\n"
            << "usage: halfwayd --probe URL [--probe-timeout-ms N]\n";
        return exit_usage;
    };
    for (std::size_t i = 0; i < args.size(); ++i) {
        const std::string& arg = args[i];
        const auto equals = arg.find('=');
        const std::string name = arg.substr(0, equals);
        std::string value;
        if (name != "--probe" && name != "--probe-timeout-ms") {
            return usage("unexpected argument '" + arg + "'");
        }
        if (equals != std::string::npos) {
            value = arg.substr(equals + 1);
        } else if (i + 1 < args.size()) {
            value = args[++i];
        } else {
            return usage(name + " needs a value");
        }
        if (name == "--probe") {
            url = value;
            continue;
        }
        std::uint64_t ms = 0;
        const auto [end, error] = std::from_chars(value.data(), value.data() + value.size(), ms);
        if (value.empty() || error != std::errc{} || end != value.data() + value.size() ||
            ms == 0) {
            return usage("--probe-timeout-ms: '" + value + "' is not a number >= 1");
        }
        timeout = std::chrono::milliseconds(ms);
    }
    if (!url) {
        return usage("no URL");
    }
    std::string error;
    const auto target = parse_probe_url(*url, error);
    if (!target) {
        return usage("'" + *url + "': " + error);
    }
    return run_probe(*target, timeout, out, err);
}

} // namespace halfway::server
