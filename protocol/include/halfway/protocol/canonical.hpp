#pragma once

#include <halfway/protocol/scene.hpp>

#include <nlohmann/json.hpp>

#include <string>

namespace halfway::protocol {

// The canonical form of a parsed scene: every default written out, material names resolved
// into the objects, transform steps composed into one matrix, fields that cannot change the
// image normalized (alphas other than the diffuse one and the background's, attenuation of
// directional lights, a spot with cutoff 180, -0). It is itself a valid scene that parses back
// to the same canonical form.
nlohmann::json canonical_json(const scene& value);

// The canonical form as compact text with sorted keys and shortest round-trip numbers.
std::string canonical_text(const scene& value);

// "sha256:" and 64 hex digits of SHA-256 over canonical_text(), except that an explicit mesh
// enters as {"sha256": mesh_digest(mesh)} rather than as its numbers and output.quality is left
// out (the ETag carries the quality a lossy format uses): equal for scenes that differ only in
// key order, whitespace, number spelling or explicitly written defaults, and cheap for a mesh
// whose digest is already known (explicit_mesh::digest).
std::string content_hash(const scene& value);

// 64 hex digits of SHA-256 over an explicit mesh's contents as the canonical form sees them
// (positions with -0 as 0, normals, normals mode, faces; triangles and faces of three alike),
// written as little-endian binary: equal exactly when the meshes' canonical texts are equal,
// and about a tenth of the cost of writing that text. Uses shape.digest when it is set.
std::string mesh_digest(const explicit_mesh& shape);

} // namespace halfway::protocol
