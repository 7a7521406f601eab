#pragma once

#include <halfway/server/jobs/render_job.hpp>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

namespace halfway::server {

class render_flights;

// A leader's duty to land its flight exactly once, held by a type: land() lands it with the
// leader's outcome, and a lead destroyed without landing lands it with none, so a job that is
// refused, dropped or abandoned never strands its followers. A lead lands only its own flight,
// never a later one of the same scene. Move-only; land() is safe from any thread, and a second
// call does nothing.
class flight_lead {
public:
    flight_lead(flight_lead&& other) noexcept;
    flight_lead& operator=(flight_lead&&) = delete;
    flight_lead(const flight_lead&) = delete;
    flight_lead& operator=(const flight_lead&) = delete;
    ~flight_lead();

    // Null `outcome`: the followers render for themselves.
    void land(const std::shared_ptr<const job_outcome>& outcome);

private:
    friend class render_flights;
    flight_lead(render_flights& flights, std::string etag, std::uint64_t flight);

    std::atomic<render_flights*> flights_;
    std::string etag_;
    std::uint64_t flight_;
};

// Single flight for /v1/render: identical scenes (the same ETag) that arrive while one of them
// is queued or rendering are rendered once. The first request leads: it queues the job as
// before. Later ones follow: they queue nothing and get the leader's outcome when it lands.
// The same ETag means the same bytes (docs/protocol.md section 8), which is what makes sharing
// safe. It holds no images: an outcome is shared by pointer while it is handed out, and a
// flight lives only while its leader's job does, so the number of flights is bounded by the
// queue capacity plus the workers.
//
// Threading: every member is safe from any thread; one mutex guards the flights, and
// landings are called outside it.
class render_flights {
public:
    // The leader's outcome: its image or a failure that belongs to the scene. Null when the
    // leader's job ended without one for reasons of its own (its deadline, its client went
    // away, the queue refused it): the follower then renders for itself.
    using landing = std::function<void(std::shared_ptr<const job_outcome>)>;

    // When an identical render is in flight: joins it (`on_landing` is called once, from the
    // thread that lands the flight) and returns nullopt. Otherwise the caller leads a new flight
    // for `etag` and gets its lead.
    std::optional<flight_lead> join(const std::string& etag, landing on_landing);

    // Flights in the air (leaders whose job has not ended).
    std::size_t size() const;

private:
    friend class flight_lead;
    // Ends flight number `flight` of `etag`, if it is still in the air: every follower's
    // landing is called with `outcome`.
    void land(const std::string& etag, std::uint64_t flight,
              const std::shared_ptr<const job_outcome>& outcome);

    struct flight_record {
        std::uint64_t number = 0;
        std::vector<landing> followers;
    };
    mutable std::mutex mutex_; // guards flights_ and next_flight_
    std::unordered_map<std::string, flight_record> flights_;
    std::uint64_t next_flight_ = 0;
};

} // namespace halfway::server
