#include <halfway/protocol/mesh_cache.hpp>

#include <functional>

namespace halfway::protocol {

std::uint64_t mesh_cache::charge(std::string_view text, const explicit_mesh& parsed) {
    return text.size() + 8 * parsed.positions.size() + 4 * parsed.indices.size() +
           4 * parsed.face_sizes.size() + (parsed.normals ? 8 * parsed.normals->size() : 0) +
           parsed.digest.size() + entry_overhead_bytes;
}

mesh_cache::key_view mesh_cache::key_of(std::string_view text, std::uint32_t max_face_vertices) {
    return {text, max_face_vertices, std::hash<std::string_view>{}(text)};
}

std::shared_ptr<const explicit_mesh> mesh_cache::find(std::string_view text,
                                                      std::uint32_t max_face_vertices) {
    const key_view wanted = key_of(text, max_face_vertices);
    std::lock_guard lock(mutex_);
    if (const auto* held = entries_.find(wanted)) {
        ++hits_;
        return *held;
    }
    ++misses_;
    return nullptr;
}

void mesh_cache::insert(std::string_view text, std::uint32_t max_face_vertices,
                        std::shared_ptr<const explicit_mesh> parsed) {
    const std::uint64_t charged = charge(text, *parsed);
    const key_view wanted = key_of(text, max_face_vertices);
    std::lock_guard lock(mutex_);
    // A mesh another request parsed meanwhile is held already, and stays as it is.
    entries_.insert(wanted, std::move(parsed), charged);
}

std::uint64_t mesh_cache::bytes() const {
    std::lock_guard lock(mutex_);
    return entries_.bytes();
}
std::size_t mesh_cache::size() const {
    std::lock_guard lock(mutex_);
    return entries_.size();
}
std::uint64_t mesh_cache::hits() const {
    std::lock_guard lock(mutex_);
    return hits_;
}
std::uint64_t mesh_cache::misses() const {
    std::lock_guard lock(mutex_);
    return misses_;
}

} // namespace halfway::protocol
