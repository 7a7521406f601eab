#include <halfway/server/http/http_problem.hpp>

namespace halfway::server {

http::status http_status(protocol::error_code code) {
    return static_cast<http::status>(protocol::describe(code).http_status);
}

response problem_response(std::span<const protocol::fault> faults, unsigned http_version,
                          std::optional<http::status> status_override) {
    nlohmann::json document = protocol::problem_document(faults);
    const http::status status = status_override.value_or(http_status(faults.front().code));
    if (status_override) {
        document["status"] = static_cast<unsigned>(status);
    }
    response answer{status, http_version};
    answer.set(http::field::content_type, "application/problem+json");
    // replace: a detail may quote invalid UTF-8 from the request body.
    answer.body() = document.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    answer.prepare_payload();
    return answer;
}

response problem_response(protocol::error_code code, std::string detail, unsigned http_version,
                          std::optional<http::status> status_override) {
    const protocol::fault single{code, std::nullopt, std::move(detail)};
    return problem_response(std::span(&single, 1), http_version, status_override);
}

} // namespace halfway::server
