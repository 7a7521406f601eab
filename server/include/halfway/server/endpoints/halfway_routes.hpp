#pragma once

#include <halfway/server/app/app_state.hpp>
#include <halfway/server/http/exchange.hpp>
#include <halfway/server/http/route_table.hpp>

#include <nlohmann/json.hpp>

#include <memory>

namespace halfway::server {

// The daemon's one route table (docs/protocol.md, server/openapi.json), its handlers bound to
// `state`.
route_table halfway_routes(const std::shared_ptr<app_state>& state);

// The route table as {"pattern": ["METHOD", ...]} (halfwayd --routes): what the OpenAPI
// check compares the document with.
nlohmann::json describe_routes(const server_config& config);

// What every connection hands its requests to: the route table, with request ids, the drain
// state and the request metrics (every 404 counted as route "other", whatever the path).
std::shared_ptr<const request_handler> make_request_handler(std::shared_ptr<app_state> state);

} // namespace halfway::server
