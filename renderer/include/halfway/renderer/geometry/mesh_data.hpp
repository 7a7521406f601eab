#pragma once

#include <glm/glm.hpp>

#include <cstdint>
#include <vector>

namespace halfway::renderer {

// Triangles ready to upload: positions in object space, in double precision (the renderer
// decides late how to bring them to float, so that large offsets cost no precision).
struct mesh_data {
    std::vector<glm::dvec3> positions;
    std::vector<glm::dvec3> normals; // unit length, one per position
    std::vector<std::uint32_t>
        indices; // triangles, counter-clockwise seen from outside (front faces)

    std::size_t vertex_count() const { return positions.size(); }
    std::size_t triangle_count() const { return indices.size() / 3; }
};

} // namespace halfway::renderer
