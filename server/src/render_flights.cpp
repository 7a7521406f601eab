#include <halfway/server/render_flights.hpp>

namespace halfway::server {

bool render_flights::join(const std::string& etag, landing on_landing) {
    std::lock_guard lock(mutex_);
    const auto [flight, created] = flights_.try_emplace(etag);
    if (created) {
        return false;
    }
    flight->second.push_back(std::move(on_landing));
    return true;
}

void render_flights::land(const std::string& etag,
                          const std::shared_ptr<const job_outcome>& outcome) {
    std::vector<landing> followers;
    {
        std::lock_guard lock(mutex_);
        const auto flight = flights_.find(etag);
        if (flight == flights_.end()) {
            return;
        }
        followers = std::move(flight->second);
        flights_.erase(flight);
    }
    for (const auto& follower : followers) {
        follower(outcome);
    }
}

std::size_t render_flights::size() const {
    std::lock_guard lock(mutex_);
    return flights_.size();
}

} // namespace halfway::server
