#include <halfway/protocol/canonical.hpp>
#include <halfway/server/jobs/job_service.hpp>
#include <halfway/server/meshes/mesh_library.hpp>

#include <utility>

namespace halfway::server {

std::string mesh_library::shared_text(const protocol::explicit_mesh& shape) {
    // The canonical form of a scene holding only this mesh, the mesh's own part: canonical.hpp
    // writes meshes only inside a scene.
    protocol::scene alone;
    alone.objects.push_back(protocol::object{shape, {}, glm::dmat4(1.0)});
    return protocol::canonical_json(alone).at("objects").at(0).at("mesh").dump();
}

protocol::mesh_store::stored mesh_library::put(protocol::explicit_mesh shape) {
    auto stored = local_.put(std::move(shape));
    if (stored.kept && shared_ != nullptr) {
        // Written again when this replica already held it: another replica's copy may have
        // expired meanwhile, and the write renews its time to live.
        shared_->share_mesh(stored.id, shared_text(*stored.mesh));
    }
    return stored;
}

std::shared_ptr<const protocol::explicit_mesh> mesh_library::resolve(std::string_view id) {
    if (auto found = local_.find(id)) {
        return found;
    }
    if (shared_ == nullptr) {
        return nullptr;
    }
    const auto text = shared_->shared_mesh(id);
    if (!text) {
        return nullptr;
    }
    auto parsed = protocol::parse_mesh(*text, bounds_);
    // A mesh past this replica's own limits, or a value that is not what its key says (written
    // by something else than a replica), is as good as absent.
    if (!parsed.value ||
        std::string(protocol::mesh_store::id_prefix) + parsed.value->digest != id) {
        return nullptr;
    }
    return local_.put(std::move(*parsed.value)).mesh;
}

bool mesh_library::erase(std::string_view id) {
    const bool here = local_.erase(id);
    const bool shared = shared_ != nullptr && shared_->unshare_mesh(id);
    return here || shared;
}

} // namespace halfway::server
