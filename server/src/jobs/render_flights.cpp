#include <halfway/server/jobs/render_flights.hpp>

namespace halfway::server {

flight_lead::flight_lead(render_flights& flights, std::string etag, std::uint64_t flight)
    : flights_(&flights), etag_(std::move(etag)), flight_(flight) {}

flight_lead::flight_lead(flight_lead&& other) noexcept
    : flights_(other.flights_.exchange(nullptr)), etag_(std::move(other.etag_)),
      flight_(other.flight_) {}

flight_lead::~flight_lead() {
    land(nullptr);
}

void flight_lead::land(const std::shared_ptr<const job_outcome>& outcome) {
    if (auto* const flights = flights_.exchange(nullptr)) {
        flights->land(etag_, flight_, outcome);
    }
}

std::optional<flight_lead> render_flights::join(const std::string& etag, landing on_landing) {
    std::lock_guard lock(mutex_);
    const auto [found, created] = flights_.try_emplace(etag);
    if (!created) {
        found->second.followers.push_back(std::move(on_landing));
        return std::nullopt;
    }
    found->second.number = ++next_flight_;
    return flight_lead(*this, etag, found->second.number);
}

void render_flights::land(const std::string& etag, std::uint64_t flight,
                          const std::shared_ptr<const job_outcome>& outcome) {
    std::vector<landing> followers;
    {
        std::lock_guard lock(mutex_);
        const auto found = flights_.find(etag);
        if (found == flights_.end() || found->second.number != flight) {
            return;
        }
        followers = std::move(found->second.followers);
        flights_.erase(found);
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
