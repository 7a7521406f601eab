#pragma once

// `halfwayd --probe URL`: one HTTP/1.1 GET, exit status 0 on a 2xx answer and 1 otherwise, so a
// container's HEALTHCHECK (or a Kubernetes exec probe) needs no curl in the image
// (docs/scaling.md).

#include <halfway/server/http/http_client.hpp>

#include <chrono>
#include <cstdint>
#include <optional>
#include <ostream>
#include <span>
#include <string>
#include <string_view>

namespace halfway::server {

// The probe's URL: plain HTTP only, it talks to the daemon on the same host or pod.
using probe_target = http_url;

// parse_http_url (http_client.hpp): `http://HOST[:PORT][/PATH]`, anything else nullopt with the
// reason in `error`.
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
