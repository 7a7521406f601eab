#pragma once

// The meshes POST /v1/meshes uploads and scenes name by reference (issue 15): this replica's
// byte-bounded store (protocol/mesh_store.hpp, --mesh-store-bytes), and the resolver the
// scene parser asks for {"mesh": {"ref": "sha256:..."}}, which counts each lookup in the
// store's hits and misses.
//
// Threading: every member is safe from any thread (the store has its own mutex).

#include <halfway/protocol/mesh_store.hpp>
#include <halfway/protocol/parse.hpp>

#include <cstdint>
#include <memory>
#include <string_view>

namespace halfway::server {

class mesh_library final : public protocol::mesh_resolver {
public:
    explicit mesh_library(std::uint64_t budget_bytes) : local_(budget_bytes) {}

    // Keeps an uploaded mesh (parse_mesh's, its digest filled in).
    protocol::mesh_store::stored put(protocol::explicit_mesh shape) {
        return local_.put(std::move(shape));
    }
    std::shared_ptr<const protocol::explicit_mesh> resolve(std::string_view id) override {
        return local_.find(id);
    }
    bool erase(std::string_view id) { return local_.erase(id); }

    std::uint64_t budget_bytes() const { return local_.budget_bytes(); }
    protocol::mesh_store::counters counters() const { return local_.snapshot(); }

private:
    protocol::mesh_store local_;
};

} // namespace halfway::server
