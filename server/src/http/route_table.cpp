#include <halfway/server/http/route_table.hpp>

#include <algorithm>

namespace halfway::server {

namespace {

// The next segment of `text` (which starts after a "/"), and `text` moved past it.
std::string_view next_segment(std::string_view& text) {
    const auto end = text.find('/');
    const auto segment = text.substr(0, end);
    text = end == std::string_view::npos ? std::string_view() : text.substr(end + 1);
    return segment;
}

} // namespace

bool match_pattern(std::string_view pattern, std::string_view path, route_parameters& parameters) {
    if (pattern.empty() || path.empty() || pattern.front() != '/' || path.front() != '/') {
        return false;
    }
    pattern.remove_prefix(1);
    path.remove_prefix(1);
    route_parameters found;
    while (true) {
        const bool pattern_ends = pattern.find('/') == std::string_view::npos;
        const bool path_ends = path.find('/') == std::string_view::npos;
        const auto expected = next_segment(pattern);
        const auto actual = next_segment(path);
        if (expected.size() > 2 && expected.front() == '{' && expected.back() == '}') {
            if (actual.empty()) {
                return false;
            }
            found.id = actual;
        } else if (expected != actual) {
            return false;
        }
        if (pattern_ends || path_ends) {
            // The same number of segments: "/v1/jobs/x/" and "/v1/jobs/x/image/more" match
            // neither job route.
            if (pattern_ends != path_ends) {
                return false;
            }
            parameters = found;
            return true;
        }
    }
}

route_table::route_table(std::vector<route> routes, route_handler fallback,
                         preflight_handler preflight)
    : routes_(std::move(routes)), fallback_(std::move(fallback)), preflight_(std::move(preflight)) {
}

std::optional<route_table::match> route_table::find(std::string_view path) const {
    for (const auto& candidate : routes_) {
        route_parameters parameters;
        if (match_pattern(candidate.pattern, path, parameters)) {
            return match{&candidate, parameters};
        }
    }
    return std::nullopt;
}

std::string route_table::allow(const route& served) {
    std::string value;
    for (const auto method : served.methods) {
        if (!value.empty()) {
            value += ", ";
        }
        value += std::string(http::to_string(method));
    }
    return value;
}

void route_table::dispatch(const exchange_ptr& request) const {
    const auto found = find(request->path());
    if (!found) {
        fallback_(request, {});
        return;
    }
    const auto& served = *found->matched;
    request->label(served.label);
    if (request->method() == http::verb::options && preflight_) {
        preflight_(request, served);
        return;
    }
    const auto& methods = served.methods;
    if (std::find(methods.begin(), methods.end(), request->method()) == methods.end()) {
        auto answer = problem_response(protocol::error_code::method_not_allowed,
                                       std::string(request->message().method_string()) +
                                           " is not allowed on " + served.label,
                                       request->version());
        answer.set(http::field::allow, allow(served));
        request->respond(std::move(answer));
        return;
    }
    served.handler(request, found->parameters);
}

} // namespace halfway::server
