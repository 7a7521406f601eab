#pragma once

#include <halfway/protocol/mesh_cache.hpp>
#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/encoding/encode.hpp>
#include <halfway/renderer/prediction/render_cost.hpp>

#include <string_view>

namespace halfway::server {

// What a scene's text is read and priced with, the same wherever a scene comes from (the body
// of /v1/render or POST /v1/jobs, or a job a replica takes from the shared stream): the limits,
// the cache of parsed explicit meshes, the uploaded meshes a scene names by reference and the
// cost model of admission. Every member is thread-safe.
struct scene_sources {
    const protocol::limits& limits;
    protocol::mesh_cache& meshes;
    protocol::mesh_resolver& references;
    const renderer::render_cost_model& cost_model;
};

struct priced_scene {
    protocol::parse_result parsed; // the scene, or the faults that refuse it
    double cost_ms = 0;            // renderer::estimate_render_ms of the scene; 0 when refused
};

// Parses and validates `text` (protocol::parse_scene) and predicts what rendering it as
// `format` costs one worker. Whether that cost is too much is the caller's to judge.
priced_scene parse_and_price(std::string_view text, renderer::image_format format,
                             const scene_sources& sources);

} // namespace halfway::server
