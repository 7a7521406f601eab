#include <halfway/server/jobs/result_cache.hpp>

namespace halfway::server {

std::optional<result_cache::entry> result_cache::find(const std::string& etag) {
    const std::lock_guard lock(mutex_);
    const auto found = entries_.find(etag);
    if (found == entries_.end()) {
        return std::nullopt;
    }
    by_use_.splice(by_use_.end(), by_use_, found->second.by_use);
    return found->second.value;
}

void result_cache::insert(const std::string& etag, entry value) {
    const std::uint64_t charge = value.image->size() + etag.size() + entry_overhead_bytes;
    const std::lock_guard lock(mutex_);
    if (charge > budget_ || entries_.count(etag) != 0) {
        return;
    }
    while (bytes_ + charge > budget_ && !by_use_.empty()) {
        const auto oldest = entries_.find(by_use_.front());
        bytes_ -= oldest->second.charged;
        entries_.erase(oldest);
        by_use_.pop_front();
    }
    slot s;
    s.value = std::move(value);
    s.charged = charge;
    s.by_use = by_use_.insert(by_use_.end(), etag);
    entries_.emplace(etag, std::move(s));
    bytes_ += charge;
}

std::uint64_t result_cache::bytes() const {
    const std::lock_guard lock(mutex_);
    return bytes_;
}

std::size_t result_cache::size() const {
    const std::lock_guard lock(mutex_);
    return entries_.size();
}

} // namespace halfway::server
