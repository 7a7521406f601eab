#pragma once

// Cross-origin use of the API from a browser (the Fetch standard's CORS protocol), for pages
// served from another origin than the daemon: --cors-origin (docs/daemon.md). Off unless an
// origin is configured.

#include <halfway/server/http/http_problem.hpp>
#include <halfway/server/http/route_table.hpp>

#include <string>
#include <string_view>
#include <vector>

namespace halfway::server {

// What a page may read of an answer beyond the CORS-safelisted headers.
inline constexpr std::string_view cors_exposed_headers =
    "Server-Timing, ETag, Halfway-Error, Halfway-Cache, Halfway-Tessellation, Location, "
    "Retry-After, X-Request-Id";
// What a page may send beyond the safelisted ones (application/json is not safelisted).
inline constexpr std::string_view cors_allowed_headers =
    "Content-Type, Accept, If-None-Match, Halfway-Deadline-Ms, X-Request-Id";
// How long a browser may keep a preflight's answer, in seconds.
inline constexpr std::string_view cors_max_age_seconds = "600";

// Empty when `origin` is "*" or an origin as a browser sends it ("scheme://host[:port]", no
// path), else why not.
std::string check_cors_origin(std::string_view origin);

// Adds the CORS headers to `answer` for a request whose Origin is `origin` (empty: none):
// Vary: Origin whenever `allowed` is not empty (the answer depends on it), and
// Access-Control-Allow-Origin and -Expose-Headers when `origin` is listed or "*" is.
void add_cors_headers(const std::vector<std::string>& allowed, std::string_view origin,
                      response& answer);

// The answer to OPTIONS on `served` (a preflight): 204 with Allow and
// Access-Control-Allow-Methods from the route's methods, -Allow-Headers and -Max-Age. The
// origin's headers are added with every other answer's (add_cors_headers).
response preflight_response(const route& served, unsigned version);

} // namespace halfway::server
