#include <halfway/server/jobs/result_cache.hpp>

#include <utility>

namespace halfway::server {

std::optional<result_cache::entry> result_cache::find(const std::string& etag) {
    const std::lock_guard lock(mutex_);
    if (const entry* held = entries_.find(etag)) {
        return *held;
    }
    return std::nullopt;
}

void result_cache::insert(const std::string& etag, entry value) {
    const std::uint64_t charge = value.image->size() + etag.size() + entry_overhead_bytes;
    const std::lock_guard lock(mutex_);
    // An image rendered twice meanwhile is held already, and stays as it is.
    entries_.insert(etag, std::move(value), charge);
}

std::uint64_t result_cache::bytes() const {
    const std::lock_guard lock(mutex_);
    return entries_.bytes();
}

std::size_t result_cache::size() const {
    const std::lock_guard lock(mutex_);
    return entries_.size();
}

} // namespace halfway::server
