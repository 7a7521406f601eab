#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <variant>

namespace halfway::protocol {

// Every limit of docs/protocol.md section 6, one type, one set of documented defaults
// (docs/limits.md repeats this table; tests/unit/protocol/limits_test.cpp keeps the two in step).
// The scene parser enforces the scene limits; the daemon enforces the others and reports all
// of them in /v1/info through to_json().
struct limits {
    // Request
    std::uint64_t max_body_bytes = 32ull << 20; // 413 past it
    std::uint32_t max_json_depth = 32;          // nested objects and arrays
    // Image
    std::uint32_t max_width = 8192;
    std::uint32_t max_height = 8192;
    std::uint64_t max_pixels = 4096ull * 4096;            // width x height
    std::uint64_t max_pixel_samples = 4096ull * 4096 * 2; // width x height x samples
    std::uint32_t max_samples = 8;                        // MSAA; one of 1, 2, 4, 8
    // Scene content
    std::uint64_t max_vertices = 1ull << 22;  // vertices drawn, all objects together
    std::uint64_t max_triangles = 1ull << 22; // triangles drawn, all objects together
    std::uint32_t max_lights = 16;
    std::uint32_t max_objects = 1024;
    std::uint32_t max_materials = 1024;
    std::uint64_t max_tessellation = 1ull << 20; // slices x stacks (divisions for a plane)
    std::uint32_t max_face_vertices = 256;       // one polygon face; ear clipping is quadratic
    double max_shininess = 1e6;
    // Daemon
    std::uint32_t queue_capacity = 64;
    std::uint32_t deadline_ms = 30'000;     // queue wait plus render, per request
    std::uint32_t result_retention_s = 300; // how long /v1/jobs results are kept
    std::uint64_t result_retention_bytes = 256ull << 20;
};

// Describes one field of `limits` for flags, environment variables, /v1/info and docs.
struct limit_field {
    std::string_view name;        // "max_width": the /v1/info key and the --max-width flag
    std::string_view description; // one line, with the unit
    std::variant<std::uint32_t limits::*, std::uint64_t limits::*, double limits::*> member;
};

std::span<const limit_field> limit_fields();

// Sets one limit from text (a flag or an environment variable). Returns an error sentence, or
// an empty string on success; the text must be a whole positive number within the field's type.
std::string set_limit(limits& target, std::string_view name, std::string_view text);

nlohmann::json to_json(const limits& values);

} // namespace halfway::protocol
