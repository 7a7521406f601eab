#pragma once

#include <halfway/server/render_job.hpp>

#include <cstddef>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

namespace halfway::server {

// Single flight for /v1/render: identical scenes (the same ETag) that arrive while one of them
// is queued or rendering are rendered once. The first request leads: it queues the job as
// before. Later ones follow: they queue nothing and get the leader's outcome when it lands.
// The same ETag means the same bytes (protocol.md section 8), which is what makes sharing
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

    // True: an identical render is in flight and `on_landing` will be called once, from the
    // thread that lands the flight. False: none was; the caller now leads a flight for `etag`
    // and must land it exactly once, however its job ends.
    bool join(const std::string& etag, landing on_landing);
    // Ends the flight for `etag`: every follower's landing is called with `outcome`.
    void land(const std::string& etag, const std::shared_ptr<const job_outcome>& outcome);

    // Flights in the air (leaders whose job has not ended).
    std::size_t size() const;

private:
    mutable std::mutex mutex_; // guards flights_
    std::unordered_map<std::string, std::vector<landing>> flights_;
};

} // namespace halfway::server
