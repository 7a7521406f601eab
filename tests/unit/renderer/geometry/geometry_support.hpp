#pragma once

// Measurements on meshes and vectors shared by the geometry tests.

#include <halfway/renderer/geometry/mesh_data.hpp>

#include <glm/glm.hpp>

#include <array>
#include <cmath>
#include <cstddef>
#include <map>

namespace halfway::renderer::testing {

// Angle between two vectors, accurate also for tiny angles (acos of a dot product is not).
inline double angle_between(glm::dvec3 a, glm::dvec3 b) {
    return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b));
}

inline std::array<glm::dvec3, 3> corners(const mesh_data& mesh, std::size_t t) {
    return {mesh.positions[mesh.indices[3 * t]], mesh.positions[mesh.indices[3 * t + 1]],
            mesh.positions[mesh.indices[3 * t + 2]]};
}

// Twice the area, along the counter-clockwise normal.
inline glm::dvec3 triangle_cross(const mesh_data& mesh, std::size_t t) {
    const auto [a, b, c] = corners(mesh, t);
    return glm::cross(b - a, c - a);
}

inline double surface_area(const mesh_data& mesh) {
    double area = 0;
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
        area += glm::length(triangle_cross(mesh, t)) / 2;
    }
    return area;
}

// Positive for a closed surface whose triangles face outward.
inline double signed_volume(const mesh_data& mesh) {
    double volume = 0;
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
        const auto [a, b, c] = corners(mesh, t);
        volume += glm::dot(a, glm::cross(b, c)) / 6;
    }
    return volume;
}

// A surface is closed and consistently oriented when every directed edge a->b between two
// positions is matched by exactly one b->a. Positions are compared exactly: the builders
// promise bit-identical seam and pole vertices.
inline bool closed_and_oriented(const mesh_data& mesh) {
    using point = std::array<double, 3>;
    auto key = [](glm::dvec3 p) {
        // -0 and +0 are the same point.
        return point{p.x + 0.0, p.y + 0.0, p.z + 0.0};
    };
    std::map<std::pair<point, point>, int> edges;
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
        const auto c = corners(mesh, t);
        for (int k = 0; k < 3; ++k) {
            ++edges[{key(c[k]), key(c[(k + 1) % 3])}];
        }
    }
    for (const auto& [edge, count] : edges) {
        const auto reverse = edges.find({edge.second, edge.first});
        if (count != 1 || reverse == edges.end() || reverse->second != 1) {
            return false;
        }
    }
    return true;
}

} // namespace halfway::renderer::testing
