#include <halfway/server/render_flights.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

namespace halfway::server {
namespace {

TEST(RenderFlights, TheFirstLeadsTheRestFollowAndAllGetTheOutcome) {
    render_flights flights;
    std::vector<std::shared_ptr<const job_outcome>> landed;
    EXPECT_FALSE(flights.join("\"a\"", [](auto) { FAIL() << "a leader is never landed on"; }));
    EXPECT_EQ(flights.size(), 1u);
    for (int i = 0; i < 3; ++i) {
        EXPECT_TRUE(flights.join("\"a\"", [&](auto outcome) { landed.push_back(outcome); }));
    }
    auto outcome = std::make_shared<job_outcome>();
    outcome->bytes = {1, 2, 3};
    flights.land("\"a\"", outcome);
    ASSERT_EQ(landed.size(), 3u);
    for (const auto& o : landed) {
        EXPECT_EQ(o, outcome); // shared, not copied
    }
    EXPECT_EQ(flights.size(), 0u);
    // Once landed, the next identical scene leads a new flight.
    EXPECT_FALSE(flights.join("\"a\"", [](auto) {}));
}

TEST(RenderFlights, OtherScenesFlyApart) {
    render_flights flights;
    int landed_b = 0;
    EXPECT_FALSE(flights.join("\"a\"", [](auto) {}));
    EXPECT_FALSE(flights.join("\"b\"", [](auto) {}));
    EXPECT_TRUE(flights.join("\"b\"", [&](auto outcome) {
        EXPECT_EQ(outcome, nullptr);
        ++landed_b;
    }));
    flights.land("\"a\"", std::make_shared<job_outcome>());
    EXPECT_EQ(landed_b, 0);
    flights.land("\"b\"", nullptr); // the leader ended without an outcome to share
    EXPECT_EQ(landed_b, 1);
    flights.land("\"b\"", nullptr); // landing twice is harmless
    EXPECT_EQ(landed_b, 1);
}

// A landing that joins again (a follower that renders for itself after a null outcome) must
// not deadlock: landings run outside the lock.
TEST(RenderFlights, ALandingMayJoinAgain) {
    render_flights flights;
    bool led_again = false;
    EXPECT_FALSE(flights.join("\"a\"", [](auto) {}));
    EXPECT_TRUE(flights.join("\"a\"", [&](auto) { led_again = !flights.join("\"a\"", {}); }));
    flights.land("\"a\"", nullptr);
    EXPECT_TRUE(led_again);
    EXPECT_EQ(flights.size(), 1u);
}

TEST(RenderFlights, EveryFollowerIsLandedOnceUnderRaces) {
    for (int round = 0; round < 50; ++round) {
        render_flights flights;
        std::atomic<int> landings{0};
        std::atomic<int> leaders{0};
        std::vector<std::thread> threads;
        for (int t = 0; t < 4; ++t) {
            threads.emplace_back([&] {
                for (int i = 0; i < 100; ++i) {
                    if (!flights.join("\"k\"", [&](auto) { ++landings; })) {
                        ++leaders;
                        flights.land("\"k\"", nullptr);
                    }
                }
            });
        }
        for (auto& t : threads) {
            t.join();
        }
        // Every join either led (and landed its own flight) or was landed exactly once.
        EXPECT_EQ(leaders + landings, 400);
        EXPECT_EQ(flights.size(), 0u);
    }
}

} // namespace
} // namespace halfway::server
