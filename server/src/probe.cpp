#include <halfway/server/net.hpp>
#include <halfway/server/probe.hpp>
#include <halfway/server/server.hpp>

#include <algorithm>
#include <charconv>
#include <memory>

namespace halfway::server {

namespace {

// /readyz and /healthz answers are a few hundred bytes; a probe of /metrics is still far
// below this. A larger answer is a malformed one for a probe.
constexpr std::uint64_t probe_body_limit = 1 << 20;
constexpr std::size_t probe_body_shown = 1024;

bool parse_port(std::string_view text, std::uint16_t& port) {
    unsigned value = 0;
    const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (text.empty() || error != std::errc{} || end != text.data() + text.size() || value == 0 ||
        value > 65535) {
        return false;
    }
    port = static_cast<std::uint16_t>(value);
    return true;
}

// One GET on its own io_context: resolve, connect, write, read. Each step's handler starts the
// next; `done` is set by the last one.
struct probe_exchange : std::enable_shared_from_this<probe_exchange> {
    probe_exchange(net::io_context& context, const probe_target& destination)
        : resolver(context), stream(context), target(destination) {
        request.method(http::verb::get);
        request.target(target.target);
        request.version(11);
        const bool ipv6 = target.host.find(':') != std::string::npos;
        request.set(http::field::host, (ipv6 ? "[" + target.host + "]" : target.host) + ":" +
                                           std::to_string(target.port));
        request.set(http::field::user_agent, std::string("halfwayd-probe/") + HALFWAY_VERSION);
        request.set(http::field::connection, "close");
        parser.body_limit(probe_body_limit);
    }

    void start() {
        resolver.async_resolve(
            target.host, std::to_string(target.port),
            [self = shared_from_this()](beast::error_code ec, tcp::resolver::results_type results) {
                if (ec) {
                    return self->fail("resolve " + self->target.host, ec);
                }
                self->stream.async_connect(
                    results, [self](beast::error_code connect_error, const tcp::endpoint&) {
                        self->on_connect(connect_error);
                    });
            });
    }

    void on_connect(beast::error_code ec) {
        if (ec) {
            return fail("connect", ec);
        }
        http::async_write(stream, request,
                          [self = shared_from_this()](beast::error_code write_error, std::size_t) {
                              if (write_error) {
                                  return self->fail("write", write_error);
                              }
                              http::async_read(self->stream, self->buffer, self->parser,
                                               [self](beast::error_code read_error, std::size_t) {
                                                   self->on_read(read_error);
                                               });
                          });
    }

    void on_read(beast::error_code ec) {
        if (ec) {
            return fail("read", ec);
        }
        done = true;
        status = parser.get().result_int();
        reason = std::string(parser.get().reason());
        body = parser.get().body();
        beast::error_code ignored;
        stream.socket().shutdown(tcp::socket::shutdown_both, ignored);
    }

    void fail(const std::string& step, beast::error_code ec) {
        done = true;
        failure = step + ": " + ec.message();
    }

    tcp::resolver resolver;
    beast::tcp_stream stream;
    probe_target target;
    http::request<http::empty_body> request;
    http::response_parser<http::string_body> parser;
    beast::flat_buffer buffer;

    bool done = false;
    unsigned status = 0;
    std::string reason;
    std::string body;
    std::string failure;
};

} // namespace

std::optional<probe_target> parse_probe_url(std::string_view url, std::string& error) {
    constexpr std::string_view scheme = "http://";
    if (url.substr(0, scheme.size()) != scheme) {
        error = "the URL must start with http:// (the probe speaks plain HTTP only)";
        return std::nullopt;
    }
    if (std::any_of(url.begin(), url.end(),
                    [](char c) { return static_cast<unsigned char>(c) <= 0x20 || c == 0x7f; })) {
        error = "the URL holds a space or a control character";
        return std::nullopt;
    }
    if (url.find('#') != std::string_view::npos) {
        error = "the URL holds a fragment (#)";
        return std::nullopt;
    }
    std::string_view rest = url.substr(scheme.size());
    const auto path_start = rest.find_first_of("/?");
    const std::string_view authority = rest.substr(0, path_start);
    probe_target target;
    if (path_start != std::string_view::npos) {
        target.target = std::string(rest.substr(path_start));
        if (target.target.front() == '?') {
            target.target.insert(0, "/");
        }
    }
    if (authority.find('@') != std::string_view::npos) {
        error = "the URL holds user information (@)";
        return std::nullopt;
    }
    std::string_view host = authority;
    std::string_view port_text;
    if (!host.empty() && host.front() == '[') {
        const auto close = host.find(']');
        if (close == std::string_view::npos) {
            error = "an IPv6 address without its closing ]";
            return std::nullopt;
        }
        const std::string_view after = host.substr(close + 1);
        host = host.substr(1, close - 1);
        if (!after.empty()) {
            if (after.front() != ':') {
                error = "text after the IPv6 address that is not :PORT";
                return std::nullopt;
            }
            port_text = after.substr(1);
            if (port_text.empty()) {
                error = "an empty port";
                return std::nullopt;
            }
        }
    } else if (const auto colon = host.find(':'); colon != std::string_view::npos) {
        port_text = host.substr(colon + 1);
        host = host.substr(0, colon);
        if (port_text.empty()) {
            error = "an empty port";
            return std::nullopt;
        }
    }
    if (host.empty()) {
        error = "the URL names no host";
        return std::nullopt;
    }
    if (!port_text.empty() && !parse_port(port_text, target.port)) {
        error = "'" + std::string(port_text) + "' is not a port from 1 to 65535";
        return std::nullopt;
    }
    target.host = std::string(host);
    return target;
}

int run_probe(const probe_target& target, std::chrono::milliseconds timeout, std::ostream& out,
              std::ostream& err) {
    net::io_context context;
    auto exchange = std::make_shared<probe_exchange>(context, target);
    exchange->start();
    // One bound for every step together, resolving included (tcp_stream's own expiry covers
    // only the socket's operations).
    context.run_for(timeout);
    if (!exchange->done) {
        err << "halfwayd --probe: no answer from " << target.host << ":" << target.port
            << " within " << timeout.count() << " ms\n";
        return 1;
    }
    if (!exchange->failure.empty()) {
        err << "halfwayd --probe: " << exchange->failure << "\n";
        return 1;
    }
    out << "HTTP " << exchange->status << " " << exchange->reason << "\n"
        << std::string_view(exchange->body).substr(0, probe_body_shown);
    if (!exchange->body.empty() && exchange->body.back() != '\n') {
        out << "\n";
    }
    return exchange->status >= 200 && exchange->status < 300 ? 0 : 1;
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
