#pragma once

#include <halfway/protocol/fault.hpp>
#include <halfway/protocol/limits.hpp>
#include <halfway/protocol/scene.hpp>

#include <optional>
#include <string_view>
#include <vector>

namespace halfway::protocol {

// At most this many faults are collected before the parser stops looking for more.
inline constexpr std::size_t max_reported_faults = 16;

struct parse_result {
    std::optional<scene> value; // set exactly when faults is empty
    std::vector<fault> faults;  // the first one is the one a problem document leads with
};

// Parses and validates a scene from JSON text (docs/protocol.md sections 2, 4 and 6). Strict: no
// unknown fields, no duplicate keys, no non-finite numbers, integers must be whole and in
// range. Never throws and never allocates in proportion to a declared size before checking it
// against `limits` with overflow-checked arithmetic.
parse_result parse_scene(std::string_view json_text, const limits& bounds = {}) noexcept;

class mesh_cache;

// The same, with explicit meshes whose exact text `meshes` holds taken from it rather than
// parsed again (mesh_cache.hpp), and meshes of at least mesh_cache::min_text_bytes of text that
// it does not hold parsed and put in it. The result is the one parse_scene(json_text, bounds)
// gives, faults included, except that every explicit mesh comes with its digest
// (explicit_mesh::digest) filled in.
parse_result parse_scene(std::string_view json_text, const limits& bounds,
                         mesh_cache* meshes) noexcept;

// The embedded default scene (protocol/default_scene.json): the classic lit gold sphere.
std::string_view default_scene_json();

} // namespace halfway::protocol
