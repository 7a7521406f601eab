#include <halfway/server/http/http_client.hpp>
#include <halfway/server/http/net.hpp>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <memory>

namespace halfway::server {

namespace {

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

bool same_name(std::string_view a, std::string_view b) {
    return std::equal(a.begin(), a.end(), b.begin(), b.end(), [](char x, char y) {
        return std::tolower(static_cast<unsigned char>(x)) ==
               std::tolower(static_cast<unsigned char>(y));
    });
}

// One request on its own io_context: resolve, connect, write, read. Each step's handler starts
// the next; `reply.answered` or `reply.failure` is set by the last one.
struct client_exchange : std::enable_shared_from_this<client_exchange> {
    client_exchange(net::io_context& context, const http_url& destination,
                    const http_request_spec& spec, std::uint64_t body_limit)
        : resolver(context), stream(context), to(destination) {
        request.method_string(spec.method);
        request.target(spec.target);
        request.version(11);
        const bool ipv6 = to.host.find(':') != std::string::npos;
        request.set(http::field::host,
                    (ipv6 ? "[" + to.host + "]" : to.host) + ":" + std::to_string(to.port));
        for (const auto& [name, value] : spec.headers) {
            request.set(name, value);
        }
        request.set(http::field::connection, "close");
        request.body() = spec.body;
        if (!spec.body.empty() || spec.method == "POST" || spec.method == "PUT") {
            request.prepare_payload();
        }
        parser.body_limit(body_limit);
    }

    void start() {
        resolver.async_resolve(
            to.host, std::to_string(to.port),
            [self = shared_from_this()](beast::error_code ec, tcp::resolver::results_type results) {
                if (ec) {
                    return self->fail("resolve " + self->to.host, ec);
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
        const auto& answer = parser.get();
        reply.answered = true;
        reply.status = answer.result_int();
        reply.reason = std::string(answer.reason());
        for (const auto& field : answer) {
            reply.headers.emplace_back(std::string(field.name_string()),
                                       std::string(field.value()));
        }
        reply.body = answer.body();
        beast::error_code ignored;
        stream.socket().shutdown(tcp::socket::shutdown_both, ignored);
    }

    void fail(const std::string& step, beast::error_code ec) {
        reply.failure = step + ": " + ec.message();
    }

    tcp::resolver resolver;
    beast::tcp_stream stream;
    http_url to;
    http::request<http::string_body> request;
    http::response_parser<http::string_body> parser;
    beast::flat_buffer buffer;
    http_reply reply;
};

} // namespace

std::string http_reply::header(std::string_view name) const {
    for (const auto& [field, value] : headers) {
        if (same_name(field, name)) {
            return value;
        }
    }
    return {};
}

std::optional<http_url> parse_http_url(std::string_view url, std::string& error) {
    constexpr std::string_view scheme = "http://";
    if (url.substr(0, scheme.size()) != scheme) {
        error = "the URL must start with http:// (plain HTTP only)";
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
    http_url target;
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

http_reply call_http(const http_url& to, const http_request_spec& request,
                     std::chrono::milliseconds timeout, std::uint64_t body_limit) {
    net::io_context context;
    auto exchange = std::make_shared<client_exchange>(context, to, request, body_limit);
    exchange->start();
    // One bound for every step together, resolving included (tcp_stream's own expiry covers
    // only the socket's operations).
    context.run_for(timeout);
    if (!exchange->reply.answered && exchange->reply.failure.empty()) {
        exchange->reply.failure = "no answer from " + to.host + ":" + std::to_string(to.port) +
                                  " within " + std::to_string(timeout.count()) + " ms";
    }
    return exchange->reply;
}

} // namespace halfway::server
