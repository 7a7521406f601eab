#pragma once

// A small HTTP/1.1 client for the daemon's own command-line clients: `halfwayd --probe` and
// `halfway render --server URL`. server/ is the only code that knows sockets (README, Layout),
// so the tool calls this library rather than opening one; nothing here names an Asio or Beast
// type, so what includes it does not compile Asio. One request per connection, plain HTTP
// only: these talk to a daemon on the same host, pod or private network, never through TLS.

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace halfway::server {

// The parts of an http:// URL a request needs.
struct http_url {
    std::string host; // a name or an address; an IPv6 literal without its brackets
    std::uint16_t port = 80;
    std::string target = "/"; // path and query, as sent in the request line
};

// `http://HOST[:PORT][/PATH]`, HOST a name, an IPv4 address or `[IPv6]`. Anything else
// (another scheme, user info, a fragment, an empty host, a port outside 1..65535, a control
// character or space) is nullopt, with the reason in `error`.
std::optional<http_url> parse_http_url(std::string_view url, std::string& error);

struct http_request_spec {
    std::string method = "GET";
    std::string target = "/";
    std::vector<std::pair<std::string, std::string>> headers; // Host and Connection are set
    std::string body;                                         // sent with Content-Length
};

struct http_reply {
    bool answered = false; // false: `failure` says why (resolve, connect, write, read, time)
    std::string failure;
    unsigned status = 0;
    std::string reason;
    std::vector<std::pair<std::string, std::string>> headers;
    std::string body;
    // The first header of that name (case-insensitive), or "".
    std::string header(std::string_view name) const;
};

// Sends one request to `to` (its host and port; the spec's target is the request line's) and
// reads the answer, all within `timeout` (resolving included), the body at most `body_limit`
// bytes (a longer one is a failure).
http_reply call_http(const http_url& to, const http_request_spec& request,
                     std::chrono::milliseconds timeout, std::uint64_t body_limit);

} // namespace halfway::server
