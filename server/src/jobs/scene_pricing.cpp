#include <halfway/server/jobs/scene_pricing.hpp>

#include <utility>

namespace halfway::server {

priced_scene parse_and_price(std::string_view text, renderer::image_format format,
                             const scene_sources& sources) {
    priced_scene priced{
        .parsed = protocol::parse_scene(text, sources.limits, &sources.meshes, &sources.references),
        .cost_ms = 0};
    if (priced.parsed.value) {
        priced.cost_ms =
            renderer::estimate_render_ms(*priced.parsed.value, format, sources.cost_model);
    }
    return priced;
}

} // namespace halfway::server
