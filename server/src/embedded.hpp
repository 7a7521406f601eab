#pragma once

#include <string_view>

namespace halfway::protocol {

// protocol/scene.schema.json, compiled into halfway_protocol by halfway_embed
// (protocol/CMakeLists.txt); protocol/ has no public header for it.
std::string_view scene_schema_json();

} // namespace halfway::protocol
