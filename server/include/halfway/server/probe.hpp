#pragma once

// `halfwayd --probe URL`: one HTTP/1.1 GET, exit status 0 on a 2xx answer and 1 otherwise, so a
// container's HEALTHCHECK (or a Kubernetes exec probe) needs no curl in the image
// (docs/scaling.md).

#include <chrono>
#include <cstdint>
#include <optional>
#include <ostream>
#include <span>
#include <string>
#include <string_view>

namespace halfway::server {

// The parts of an http:// URL the probe needs. Only plain HTTP: the probe talks to the daemon
// on the same host or pod, never through TLS.
struct probe_target {
    std::string host; // a name or an address; an IPv6 literal without its brackets
    std::uint16_t port = 80;
    std::string target = "/"; // path and query, as sent in the request line
};

// `http://HOST[:PORT][/PATH]`, HOST a name, an IPv4 address or `[IPv6]`. Anything else
// (another scheme, user info, a fragment, an empty host, a port outside 1..65535, a control
// character or space) is nullopt, with the reason in `error`.
std::optional<probe_target> parse_probe_url(std::string_view url, std::string& error);

inline constexpr std::chrono::milliseconds default_probe_timeout{2000};

// GETs `target` within `timeout` (resolve, connect, write and read together). Writes the status
// line and up to 1 KiB of the body to `out` (the HEALTHCHECK output `docker inspect` keeps), a
// failure's reason to `err`. Returns 0 for a 2xx answer, 1 for any other answer, a refused or
// timed-out connection, or a malformed answer.
int run_probe(const probe_target& target, std::chrono::milliseconds timeout, std::ostream& out,
              std::ostream& err);

// The whole `--probe` command line: `--probe URL` or `--probe=URL`, optionally
// `--probe-timeout-ms N` (or `=N`, default 2000). Exit status 2 for a usage error (a bad URL,
// an unknown argument), else run_probe's.
int probe_command(std::span<const std::string> args, std::ostream& out, std::ostream& err);

} // namespace halfway::server
