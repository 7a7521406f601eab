#pragma once

#include <string_view>

namespace halfway::protocol {

// protocol/scene.schema.json, compiled into halfway_protocol by halfway_embed
// (protocol/CMakeLists.txt); protocol/ has no public header for it.
std::string_view scene_schema_json();

} // namespace halfway::protocol

namespace halfway::server {

// server/openapi.json, compiled into halfway_server by halfway_embed (server/CMakeLists.txt).
std::string_view openapi_json();

} // namespace halfway::server
