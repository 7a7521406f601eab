#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace halfway::protocol {

// Every error code of docs/protocol.md section 5, in one place with its HTTP status and title.
// The server maps faults to responses through describe(); nothing else spells a status.
enum class error_code {
    invalid_json,
    unknown_field,
    missing_field,
    wrong_type,
    invalid_value,
    degenerate_camera,
    index_out_of_range,
    too_large,
    unsupported_media_type,
    not_acceptable,
    method_not_allowed,
    queue_full,
    deadline_exceeded,
    not_ready,
    not_found,
    render_failed,
    too_costly,
    job_store_unavailable,
    unknown_mesh,
    bad_model,
};

struct error_code_info {
    error_code code;
    std::string_view name;  // the wire spelling: "invalid_value"
    std::string_view title; // RFC 9457 "title": "Invalid value"
    int http_status;
    // What the code means and what a client does about it: the page GET /errors/{name} serves
    // (the problem's "type" URI), one or two sentences each.
    std::string_view meaning;
    std::string_view remedy;
};

const error_code_info& describe(error_code code);
std::span<const error_code_info> all_error_codes();
std::optional<error_code> error_code_from_name(std::string_view name);

} // namespace halfway::protocol
