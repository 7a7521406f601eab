#pragma once

#include <halfway/server/http/exchange.hpp>

#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace halfway::server {

// The path parameters a pattern captured: {id} in "/v1/jobs/{id}".
struct route_parameters {
    std::string_view id;
};

using route_handler = std::function<void(const exchange_ptr&, const route_parameters&)>;
struct route;
// Answers OPTIONS on a route (a CORS preflight) from what the route serves.
using preflight_handler = std::function<void(const exchange_ptr&, const route&)>;

// One route: the methods it serves, its path pattern, its /metrics label and its handler.
// A pattern is literal segments and "{name}" segments, each of which matches one non-empty
// segment without "/". HEAD is served where GET is only if it is listed.
struct route {
    std::vector<http::verb> methods;
    std::string pattern;
    std::string label;
    route_handler handler;
};

// THE list of the daemon's routes (as cpp-httplib and Drogon keep theirs): it dispatches,
// answers 405 with Allow from the methods of the route that matched, gives every request its
// metrics label, and is what the OpenAPI document is checked against.
class route_table {
public:
    // `fallback`: for a path no route matches (static files, else 404); it labels the
    // request itself. `preflight`: OPTIONS on a route, when set (else OPTIONS is 405 like any
    // method the route does not list).
    route_table(std::vector<route> routes, route_handler fallback,
                preflight_handler preflight = {});

    void dispatch(const exchange_ptr& request) const;

    struct match {
        const route* matched = nullptr;
        route_parameters parameters;
    };
    // The route whose pattern `path` matches, if any.
    std::optional<match> find(std::string_view path) const;

    std::span<const route> routes() const { return routes_; }

    // The Allow value of `served`: its methods, comma separated, in the table's order.
    static std::string allow(const route& served);

private:
    std::vector<route> routes_;
    route_handler fallback_;
    preflight_handler preflight_;
};

// Whether `path` matches `pattern`; the {id} segment's text goes into `parameters`.
bool match_pattern(std::string_view pattern, std::string_view path, route_parameters& parameters);

} // namespace halfway::server
