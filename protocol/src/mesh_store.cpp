#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/mesh_store.hpp>

#include <algorithm>
#include <utility>

namespace halfway::protocol {

mesh_facts facts_of(const explicit_mesh& shape) {
    mesh_facts facts;
    facts.vertices = shape.vertex_count();
    facts.faces = shape.face_sizes.size();
    for (const std::uint32_t size : shape.face_sizes) {
        facts.triangles += size - 2;
    }
    for (std::size_t i = 0; i + 2 < shape.positions.size(); i += 3) {
        const glm::dvec3 p(shape.positions[i], shape.positions[i + 1], shape.positions[i + 2]);
        facts.low = i == 0 ? p : glm::min(facts.low, p);
        facts.high = i == 0 ? p : glm::max(facts.high, p);
    }
    return facts;
}

std::string mesh_store::id_of(const explicit_mesh& shape) {
    return std::string(id_prefix) + mesh_digest(shape);
}

bool mesh_store::well_formed(std::string_view id) {
    if (id.size() != id_prefix.size() + 64 || id.substr(0, id_prefix.size()) != id_prefix) {
        return false;
    }
    const std::string_view hex = id.substr(id_prefix.size());
    return std::all_of(hex.begin(), hex.end(),
                       [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); });
}

std::uint64_t mesh_store::charge(const explicit_mesh& shape) {
    return 8 * shape.positions.size() + 4 * shape.indices.size() + 4 * shape.face_sizes.size() +
           (shape.normals ? 8 * shape.normals->size() : 0) + shape.digest.size() +
           entry_overhead_bytes;
}

mesh_store::stored mesh_store::put(explicit_mesh shape) {
    if (shape.digest.empty()) {
        shape.digest = mesh_digest(shape);
    }
    stored result;
    result.id = std::string(id_prefix) + shape.digest;
    const std::uint64_t charged = charge(shape);
    std::lock_guard lock(mutex_);
    if (const auto* held = entries_.find(result.id)) {
        result.kept = true;
        result.mesh = *held;
        return result;
    }
    result.created = true;
    result.mesh = std::make_shared<const explicit_mesh>(std::move(shape));
    result.kept =
        entries_.insert(result.id, result.mesh, charged,
                        [this](const auto& /*id*/, const auto& /*mesh*/) { ++counts_.evictions; });
    return result;
}

std::shared_ptr<const explicit_mesh> mesh_store::find(std::string_view id) {
    std::lock_guard lock(mutex_);
    if (const auto* held = entries_.find(id)) {
        ++counts_.hits;
        return *held;
    }
    ++counts_.misses;
    return nullptr;
}

bool mesh_store::erase(std::string_view id) {
    std::lock_guard lock(mutex_);
    return entries_.erase(id).has_value();
}

mesh_store::counters mesh_store::snapshot() const {
    std::lock_guard lock(mutex_);
    counters out = counts_;
    out.bytes = entries_.bytes();
    out.entries = entries_.size();
    return out;
}

} // namespace halfway::protocol
