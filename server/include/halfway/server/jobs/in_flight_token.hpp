#pragma once

#include <atomic>
#include <cstddef>
#include <utility>

namespace halfway::server {

// Counts one unit of work in flight (a render request, a job, a body handed to the parsers) for as
// long as it lives: the counter goes up on construction and down on destruction. Moved, never
// copied.
class in_flight_token {
public:
    explicit in_flight_token(std::atomic<std::size_t>& counter) : counter_(&counter) {
        ++*counter_;
    }
    in_flight_token(in_flight_token&& other) noexcept
        : counter_(std::exchange(other.counter_, nullptr)) {}
    in_flight_token& operator=(in_flight_token&&) = delete;
    in_flight_token(const in_flight_token&) = delete;
    in_flight_token& operator=(const in_flight_token&) = delete;
    ~in_flight_token() {
        if (counter_ != nullptr) {
            --*counter_;
        }
    }

private:
    std::atomic<std::size_t>* counter_;
};

} // namespace halfway::server
