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

// "sha256:" and 64 hex digits of SHA-256 over canonical_text(): equal for scenes that differ
// only in key order, whitespace, number spelling or explicitly written defaults.
std::string content_hash(const scene& value);

} // namespace halfway::protocol
