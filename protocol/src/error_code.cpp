#include <halfway/protocol/error_code.hpp>

#include <array>

namespace halfway::protocol {

namespace {

// Ordered as the enum: describe() indexes by the enumerator. too_large is 413 whatever limit
// was passed (RFC 9110: content larger than the server is willing to process), so one code
// always means one status.
constexpr std::array table{
    error_code_info{error_code::invalid_json, "invalid_json", "Invalid JSON", 400},
    error_code_info{error_code::unknown_field, "unknown_field", "Unknown field", 400},
    error_code_info{error_code::missing_field, "missing_field", "Missing field", 400},
    error_code_info{error_code::wrong_type, "wrong_type", "Wrong type", 400},
    error_code_info{error_code::invalid_value, "invalid_value", "Invalid value", 400},
    error_code_info{error_code::degenerate_camera, "degenerate_camera", "Degenerate camera", 400},
    error_code_info{error_code::index_out_of_range, "index_out_of_range", "Index out of range",
                    400},
    error_code_info{error_code::too_large, "too_large", "Too large", 413},
    error_code_info{error_code::unsupported_media_type, "unsupported_media_type",
                    "Unsupported media type", 415},
    error_code_info{error_code::not_acceptable, "not_acceptable", "Not acceptable", 406},
    error_code_info{error_code::method_not_allowed, "method_not_allowed", "Method not allowed",
                    405},
    error_code_info{error_code::queue_full, "queue_full", "Queue full", 503},
    error_code_info{error_code::deadline_exceeded, "deadline_exceeded", "Deadline exceeded", 504},
    error_code_info{error_code::not_ready, "not_ready", "Not ready", 409},
    error_code_info{error_code::not_found, "not_found", "Not found", 404},
    error_code_info{error_code::render_failed, "render_failed", "Render failed", 500},
    // The scene is valid but its predicted render cost (renderer/render_cost.hpp) is past
    // halfwayd's --max-render-cost: 422, the request is understood and refused as it stands.
    error_code_info{error_code::too_costly, "too_costly", "Too costly", 422},
    // halfwayd --job-store names a shared store (Redis) that cannot be reached: /v1/jobs cannot
    // be served by this replica now, while /v1/render still is.
    error_code_info{error_code::job_store_unavailable, "job_store_unavailable",
                    "Job store unavailable", 503},
};

constexpr bool table_follows_enum() {
    for (std::size_t i = 0; i < table.size(); ++i) {
        if (static_cast<std::size_t>(table[i].code) != i) {
            return false;
        }
    }
    return true;
}
static_assert(table_follows_enum(), "error code table must list the enumerators in order");

} // namespace

const error_code_info& describe(error_code code) {
    return table[static_cast<std::size_t>(code)];
}

std::span<const error_code_info> all_error_codes() {
    return table;
}

std::optional<error_code> error_code_from_name(std::string_view name) {
    for (const auto& info : table) {
        if (info.name == name) {
            return info.code;
        }
    }
    return std::nullopt;
}

} // namespace halfway::protocol
