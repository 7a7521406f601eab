#pragma once

#include <halfway/protocol/error_code.hpp>
#include <halfway/protocol/fault.hpp>
#include <halfway/server/http/net.hpp>

#include <optional>
#include <span>
#include <string>

namespace halfway::server {

using response = http::response<http::string_body>;

// THE mapping from protocol error codes to HTTP statuses: the table in protocol::describe.
http::status http_status(protocol::error_code code);

// An application/problem+json response (RFC 9457) for `faults` (not empty), with the status of
// the first fault's code. `status_override` is for the two answers whose status no error code
// carries: 431 (oversize headers, code too_large) and /readyz's 503 (code not_ready); the
// document's "status" member follows it.
response problem_response(std::span<const protocol::fault> faults, unsigned http_version,
                          std::optional<http::status> status_override = std::nullopt);

// The same for one fault with no place in the body.
response problem_response(protocol::error_code code, std::string detail, unsigned http_version,
                          std::optional<http::status> status_override = std::nullopt);

} // namespace halfway::server
