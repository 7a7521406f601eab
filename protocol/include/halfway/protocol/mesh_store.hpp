#pragma once

// Meshes uploaded once and named by reference (POST /v1/meshes, docs/daemon.md): each explicit mesh
// is kept under its content id, "sha256:" followed by mesh_digest() of its canonical contents
// (canonical.hpp), so uploading the same mesh again, whatever the spelling of its numbers, gives
// the same id. Bounded by bytes (each entry is charged its arrays and entry_overhead_bytes, as
// mesh_cache charges its entries, less the text); the least recently used go first; a mesh larger
// than the whole budget is not kept.
//
// Threading: every member is safe from any thread; one mutex guards the entries.

#include <halfway/protocol/byte_budget_lru.hpp>
#include <halfway/protocol/scene.hpp>

#include <glm/glm.hpp>

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>

namespace halfway::protocol {

// What GET /v1/meshes/{id} reports of a mesh.
struct mesh_facts {
    std::uint64_t vertices = 0;
    std::uint64_t faces = 0;
    std::uint64_t triangles = 0; // after the fan triangulation of polygons: sum of (size - 2)
    glm::dvec3 low{0};           // the axis-aligned bounds of the positions; zero when empty
    glm::dvec3 high{0};
};

mesh_facts facts_of(const explicit_mesh& shape);

class mesh_store {
public:
    static constexpr std::uint64_t entry_overhead_bytes = 256;
    static constexpr std::string_view id_prefix = "sha256:";

    struct counters {
        std::uint64_t bytes = 0;     // charged by the entries held now
        std::uint64_t entries = 0;   // held now
        std::uint64_t hits = 0;      // find() that found
        std::uint64_t misses = 0;    // find() that did not
        std::uint64_t evictions = 0; // entries pushed out by the byte budget
    };

    struct stored {
        std::string id;
        bool created = false; // false: the store held this mesh already
        bool kept = false;    // false: larger than the whole budget (or the budget is 0)
        std::shared_ptr<const explicit_mesh> mesh;
    };

    explicit mesh_store(std::uint64_t budget_bytes) : entries_(budget_bytes) {}

    // "sha256:" + mesh_digest(shape).
    static std::string id_of(const explicit_mesh& shape);
    // Whether `id` is spelt as an id can be: the prefix and 64 lower-case hex digits.
    static bool well_formed(std::string_view id);
    // What an entry for `shape` is charged.
    static std::uint64_t charge(const explicit_mesh& shape);

    // Keeps `shape` (its digest filled in) under its id; the least recently used entries make
    // room. A mesh the store holds already is only marked as used.
    stored put(explicit_mesh shape);
    // The mesh under `id`, marked as used; null if the store does not hold it.
    std::shared_ptr<const explicit_mesh> find(std::string_view id);
    // Removes the mesh under `id`; false if the store did not hold it.
    bool erase(std::string_view id);

    std::uint64_t budget_bytes() const { return entries_.budget(); }
    counters snapshot() const;

private:
    mutable std::mutex mutex_; // guards every member below
    byte_budget_lru<std::string, std::shared_ptr<const explicit_mesh>, string_hash> entries_;
    counters counts_; // hits, misses and evictions; snapshot() adds bytes and entries
};

} // namespace halfway::protocol
