#include <halfway/server/http/cors.hpp>

#include <algorithm>

namespace halfway::server {

std::string check_cors_origin(std::string_view origin) {
    if (origin == "*") {
        return {};
    }
    const auto scheme_end = origin.find("://");
    const auto scheme = origin.substr(0, scheme_end);
    if (scheme_end == std::string_view::npos || (scheme != "http" && scheme != "https")) {
        return "'" + std::string(origin) + "' is not * or an http:// or https:// origin";
    }
    const auto authority = origin.substr(scheme_end + 3);
    if (authority.empty() || authority.find_first_of("/?# ") != std::string_view::npos) {
        return "'" + std::string(origin) +
               "' is not an origin: scheme://host[:port], without a path or a trailing /";
    }
    return {};
}

void add_cors_headers(const std::vector<std::string>& allowed, std::string_view origin,
                      response& answer) {
    if (allowed.empty()) {
        return;
    }
    // Caches keep one answer per Origin: the next origin may not be allowed.
    if (const auto vary = answer[http::field::vary]; vary.empty()) {
        answer.set(http::field::vary, "Origin");
    } else {
        answer.set(http::field::vary, std::string(vary) + ", Origin");
    }
    if (origin.empty()) {
        return;
    }
    const bool any = std::find(allowed.begin(), allowed.end(), "*") != allowed.end();
    if (!any && std::find(allowed.begin(), allowed.end(), origin) == allowed.end()) {
        return; // the browser then keeps the answer from the page
    }
    answer.set(http::field::access_control_allow_origin, any ? std::string_view("*") : origin);
    answer.set(http::field::access_control_expose_headers, cors_exposed_headers);
}

response preflight_response(const route& served, unsigned version) {
    response answer{http::status::no_content, version};
    const std::string methods = route_table::allow(served);
    answer.set(http::field::allow, methods + ", OPTIONS");
    answer.set(http::field::access_control_allow_methods, methods);
    answer.set(http::field::access_control_allow_headers, cors_allowed_headers);
    answer.set(http::field::access_control_max_age, cors_max_age_seconds);
    return answer;
}

} // namespace halfway::server
