#pragma once

#include <halfway/protocol/fault.hpp>
#include <halfway/protocol/limits.hpp>
#include <halfway/protocol/scene.hpp>

#include <memory>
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

// Where the meshes a scene names by reference, {"mesh": {"ref": "sha256:..."}}, are found
// (mesh_store.hpp keeps uploaded ones; the daemon's resolver also asks the shared store).
class mesh_resolver {
public:
    virtual ~mesh_resolver() = default;
    // The mesh under `id` (well formed: mesh_store::well_formed), its digest filled in; null
    // when there is none. Called from the parsing thread; must be safe from any thread.
    virtual std::shared_ptr<const explicit_mesh> resolve(std::string_view id) = 0;
};

// The same, with explicit meshes whose exact text `meshes` holds taken from it rather than
// parsed again (mesh_cache.hpp), and meshes of at least mesh_cache::min_text_bytes of text that
// it does not hold parsed and put in it. The result is the one parse_scene(json_text, bounds)
// gives, faults included, except that every explicit mesh comes with its digest
// (explicit_mesh::digest) filled in.
// A mesh reference is looked up in `references`: the object gets a copy of the mesh found,
// digest included, so the scene's content hash and the renderer's geometry cache are those of
// the same mesh sent inline. Not found (or no `references`) is unknown_mesh at the reference's
// pointer (…/mesh/ref).
parse_result parse_scene(std::string_view json_text, const limits& bounds, mesh_cache* meshes,
                         mesh_resolver* references = nullptr) noexcept;

// One explicit mesh on its own (POST /v1/meshes): the JSON of an object's "mesh" value for an
// explicit mesh, with the same faults at pointers into this body, and the scene limits that
// one object's mesh could pass (max_body_bytes, max_json_depth, max_face_vertices,
// max_vertices, max_triangles). A primitive or a reference is not an explicit mesh.
struct mesh_parse_result {
    std::optional<explicit_mesh> value; // set exactly when faults is empty; digest filled in
    std::vector<fault> faults;
};
mesh_parse_result parse_mesh(std::string_view json_text, const limits& bounds) noexcept;

// The embedded default scene (protocol/default_scene.json): the classic lit gold sphere.
std::string_view default_scene_json();

} // namespace halfway::protocol
