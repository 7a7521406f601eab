#pragma once

#include <halfway/protocol/byte_budget_lru.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

namespace halfway::server {

// Finished /v1/render images by their ETag (canonical-scene hash, format, renderer version),
// so an identical scene is answered without rendering: identical requests give byte-identical
// images (docs/protocol.md section 8), which is what makes this safe. Bounded by bytes
// (--result-cache-bytes; 0 turns it off): each entry is charged its image plus its key plus
// entry_overhead_bytes, the least recently used go first, an image larger than the whole
// budget is not kept.
//
// Threading: every member is safe from any thread; one mutex guards the entries.
class result_cache {
public:
    static constexpr std::uint64_t entry_overhead_bytes = 256;

    struct entry {
        std::shared_ptr<const std::string> image;
        std::string tessellation;  // the Halfway-Tessellation of the render, if any
        std::string shading_error; // its Halfway-Error
    };

    explicit result_cache(std::uint64_t budget_bytes) : entries_(budget_bytes) {}

    std::optional<entry> find(const std::string& etag);
    void insert(const std::string& etag, entry value);

    std::uint64_t bytes() const;
    std::size_t size() const;

private:
    mutable std::mutex mutex_; // guards every member below
    protocol::byte_budget_lru<std::string, entry> entries_;
};

} // namespace halfway::server
