#pragma once

// The meshes POST /v1/meshes uploads and scenes name by reference: this replica's
// byte-bounded store (protocol/mesh_store.hpp, --mesh-store-bytes), and the resolver the
// scene parser asks for {"mesh": {"ref": "sha256:..."}}. With a shared job store (Redis,
// docs/scaling.md) an upload is also written there, and a lookup this replica's store misses
// reads it from there and keeps it, so a mesh uploaded to one replica renders on every one.
//
// Threading: every member is safe from any thread (the store has its own mutex). put, resolve
// and erase may make a blocking round trip to the shared store: call them on the parse pool,
// never on the I/O thread.

#include <halfway/protocol/limits.hpp>
#include <halfway/protocol/mesh_store.hpp>
#include <halfway/protocol/parse.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace halfway::server {

class job_service;

class mesh_library final : public protocol::mesh_resolver {
public:
    mesh_library(std::uint64_t budget_bytes, const protocol::limits& bounds)
        : local_(budget_bytes), bounds_(bounds) {}

    // The job service whose store is shared with the other replicas (job_service's
    // share_mesh, shared_mesh, unshare_mesh); it outlives this library. Set once, before any
    // request.
    void share_through(job_service* shared) { shared_ = shared; }

    // Keeps an uploaded mesh (parse_mesh's, its digest filled in), and shares it when kept.
    protocol::mesh_store::stored put(protocol::explicit_mesh shape);
    // This replica's mesh under `id`, else the shared store's (kept here from then on).
    std::shared_ptr<const protocol::explicit_mesh> resolve(std::string_view id) override;
    // Removes the mesh here and from the shared store; false if neither held it.
    bool erase(std::string_view id);

    std::uint64_t budget_bytes() const { return local_.budget_bytes(); }
    protocol::mesh_store::counters counters() const { return local_.snapshot(); }

    // The text a mesh is shared as: its canonical JSON, which parse_mesh reads back to the same
    // mesh and digest (numbers in their shortest round-trip form).
    static std::string shared_text(const protocol::explicit_mesh& shape);

private:
    protocol::mesh_store local_;
    const protocol::limits bounds_;
    job_service* shared_ = nullptr;
};

} // namespace halfway::server
