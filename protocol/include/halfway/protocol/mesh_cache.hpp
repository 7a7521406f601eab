#pragma once

#include <halfway/protocol/byte_budget_lru.hpp>
#include <halfway/protocol/scene.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>

namespace halfway::protocol {

// Explicit meshes already parsed and validated, by the exact text of their JSON value, so that
// a scene that changes only its lights or camera does not parse its megabytes of vertices
// again (parse_scene with a cache, parse.hpp). The key is the text itself: a lookup hashes it
// and compares it byte for byte, so a hit is the same mesh, never a collision. Meshes with
// less text than min_text_bytes are not kept: they parse in less time than a lookup saves.
// Bounded by bytes: each entry is charged its text, its vertex and index arrays and
// entry_overhead_bytes; the least recently used go first; 0 turns it off.
//
// The meshes are kept with their digest (explicit_mesh::digest) filled in, which is what
// content_hash and the renderer's geometry cache key on.
//
// Threading: every member is safe from any thread; one mutex guards the entries.
class mesh_cache {
public:
    static constexpr std::size_t min_text_bytes = 64 * 1024;
    static constexpr std::uint64_t entry_overhead_bytes = 256;

    explicit mesh_cache(std::uint64_t budget_bytes) : entries_(budget_bytes) {}

    // The mesh parsed from exactly `text` under a max_face_vertices limit of
    // `max_face_vertices` (the one limit a valid mesh's validation depends on), or null.
    std::shared_ptr<const explicit_mesh> find(std::string_view text,
                                              std::uint32_t max_face_vertices);
    void insert(std::string_view text, std::uint32_t max_face_vertices,
                std::shared_ptr<const explicit_mesh> parsed);

    std::uint64_t bytes() const;
    std::size_t size() const;
    std::uint64_t hits() const;
    std::uint64_t misses() const;

    // What an entry for `text` and `parsed` is charged.
    static std::uint64_t charge(std::string_view text, const explicit_mesh& parsed);

private:
    // An entry's key: the text and the limit it was validated under, with the text's hash,
    // computed once outside the lock and never again. Looked up by a view, so a lookup copies
    // no text.
    struct key_view {
        std::string_view text;
        std::uint32_t max_face_vertices = 0;
        std::size_t hash = 0;
    };
    struct key {
        std::string text;
        std::uint32_t max_face_vertices = 0;
        std::size_t hash = 0;
        explicit key(key_view view)
            : text(view.text), max_face_vertices(view.max_face_vertices), hash(view.hash) {}
        operator key_view() const { return {text, max_face_vertices, hash}; }
    };
    struct key_hash {
        using is_transparent = void;
        std::size_t operator()(key_view k) const noexcept { return k.hash; }
    };
    struct key_eq {
        using is_transparent = void;
        bool operator()(key_view a, key_view b) const noexcept {
            return a.max_face_vertices == b.max_face_vertices && a.text == b.text;
        }
    };
    static key_view key_of(std::string_view text, std::uint32_t max_face_vertices);

    mutable std::mutex mutex_; // guards every member below
    byte_budget_lru<key, std::shared_ptr<const explicit_mesh>, key_hash, key_eq> entries_;
    std::uint64_t hits_ = 0;
    std::uint64_t misses_ = 0;
};

} // namespace halfway::protocol
