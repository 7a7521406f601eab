#include <halfway/protocol/mesh_cache.hpp>

#include <functional>

namespace halfway::protocol {

std::uint64_t mesh_cache::charge(std::string_view text, const explicit_mesh& parsed) {
    return text.size() + 8 * parsed.positions.size() + 4 * parsed.indices.size() +
           4 * parsed.face_sizes.size() + (parsed.normals ? 8 * parsed.normals->size() : 0) +
           parsed.digest.size() + entry_overhead_bytes;
}

std::shared_ptr<const explicit_mesh> mesh_cache::find(std::string_view text,
                                                      std::uint32_t max_face_vertices) {
    const std::size_t hash = std::hash<std::string_view>{}(text);
    std::lock_guard lock(mutex_);
    const auto [first, last] = by_hash_.equal_range(hash);
    for (auto it = first; it != last; ++it) {
        slot& entry = *it->second;
        if (entry.max_face_vertices == max_face_vertices && entry.text == text) {
            by_use_.splice(by_use_.end(), by_use_, it->second);
            ++hits_;
            return entry.mesh;
        }
    }
    ++misses_;
    return nullptr;
}

void mesh_cache::insert(std::string_view text, std::uint32_t max_face_vertices,
                        std::shared_ptr<const explicit_mesh> parsed) {
    const std::uint64_t charged = charge(text, *parsed);
    if (charged > budget_) {
        return;
    }
    const std::size_t hash = std::hash<std::string_view>{}(text);
    std::lock_guard lock(mutex_);
    const auto [first, last] = by_hash_.equal_range(hash);
    for (auto it = first; it != last; ++it) {
        if (it->second->max_face_vertices == max_face_vertices && it->second->text == text) {
            return; // another request parsed the same mesh meanwhile
        }
    }
    while (bytes_ + charged > budget_) {
        const slot& oldest = by_use_.front();
        const auto [from, to] = by_hash_.equal_range(oldest.hash);
        for (auto it = from; it != to; ++it) {
            if (it->second == by_use_.begin()) {
                by_hash_.erase(it);
                break;
            }
        }
        bytes_ -= oldest.charged;
        by_use_.pop_front();
    }
    by_use_.push_back(slot{std::string(text), max_face_vertices, std::move(parsed), charged, hash});
    by_hash_.emplace(hash, std::prev(by_use_.end()));
    bytes_ += charged;
}

std::uint64_t mesh_cache::bytes() const {
    std::lock_guard lock(mutex_);
    return bytes_;
}
std::size_t mesh_cache::size() const {
    std::lock_guard lock(mutex_);
    return by_use_.size();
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
