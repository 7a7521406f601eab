#pragma once

#include <string_view>

namespace halfway::server {

// The OpenAPI document GET /v1/openapi.json serves: server/openapi.json with the scene schema
// (protocol/scene.schema.json, the one schema) bundled into components/schemas/scene (its $id
// and $schema dropped, its #/$defs/ references rebased, its boolean subschemas written as the
// equivalent objects) and the embedded default scene added as a request body example, so the
// document resolves offline (no $ref leaves it). Built once, on first use.
std::string_view bundled_openapi_json();

} // namespace halfway::server
