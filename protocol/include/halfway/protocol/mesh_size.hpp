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

// The most "auto" may choose, before max_tessellation: 1024 slices, 512 stacks. This is the
// documented upper bound (docs/scene.md) that every limit is checked against; the renderer's
// choice (renderer/prediction/auto_tessellation.hpp) never goes past most_auto_may_choose().
inline constexpr std::uint32_t auto_slices_bound = 1024;
inline constexpr std::uint32_t auto_stacks_bound = 512;

struct grid_size {
    std::uint32_t slices = 0;
    std::uint32_t stacks = 0;

    friend bool operator==(const grid_size&, const grid_size&) = default;
};

// The largest slices and stacks the primitive may be drawn with: a fixed count as it is, an
// "auto" one at most auto_slices_bound / auto_stacks_bound, both halved (slices first) while
// slices x stacks is past the max_tessellation its "auto" was parsed under and an "auto" count
// can halve without going below its minimum. Never below the minimums, so a fixed count that
// is too large may leave it past max_tessellation (the parser then rejects it).
grid_size most_auto_may_choose(const sphere& shape);
grid_size most_auto_may_choose(const torus& shape);

// A teapot's "auto" subdivisions: at most auto_subdivisions_bound (32 x 128^2 cells, the
// sphere's 1024 x 512), halved while 32 n^2 is past the max_tessellation its "auto" was parsed
// under and n / 2 >= 1; a fixed count as it is.
inline constexpr std::uint32_t auto_subdivisions_bound = 128;
std::uint32_t most_auto_may_choose(const teapot& shape);

// What a mesh costs to draw; for an "auto" count, the most it may choose (most_auto_may_choose).
// Overflow-checked; nullopt when a count does not fit in 64 bits.
std::optional<mesh_size> drawn_size(const mesh& shape);

// slices x stacks for the tessellated primitives (divisions_x x divisions_z for a plane,
// 32 subdivisions^2 for a teapot), with an "auto" count at the most it may choose; 0 for the box
// and for explicit meshes; nullopt on overflow.
std::optional<std::uint64_t> tessellation(const mesh& shape);

} // namespace halfway::protocol
