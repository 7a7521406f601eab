#pragma once

#include <halfway/protocol/scene.hpp>

#include <cstdint>
#include <optional>

namespace halfway::protocol {

// What a mesh costs to draw. Exact for primitives (the geometry code produces exactly these
// counts, and a test holds it to that); an upper bound for explicit meshes, whose zero-area
// faces are dropped when the geometry is built.
struct mesh_size {
    std::uint64_t vertices = 0;
    std::uint64_t triangles = 0;
};

// Overflow-checked; nullopt when a count does not fit in 64 bits.
std::optional<mesh_size> drawn_size(const mesh& shape);

// slices x stacks for the tessellated primitives (divisions_x x divisions_z for a plane),
// 0 for the box and for explicit meshes; nullopt on overflow.
std::optional<std::uint64_t> tessellation(const mesh& shape);

} // namespace halfway::protocol
