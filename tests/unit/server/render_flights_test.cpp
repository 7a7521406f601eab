#include <halfway/server/jobs/render_flights.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <optional>
#include <thread>
#include <vector>

namespace halfway::server {
namespace {

TEST(RenderFlights, TheFirstLeadsTheRestFollowAndAllGetTheOutcome) {
    render_flights flights;
    std::vector<std::shared_ptr<const job_outcome>> landed;
    auto lead = flights.join("\"a\"", [](auto) { FAIL() << "a leader is never landed on"; });
    EXPECT_TRUE(lead);
    EXPECT_EQ(flights.size(), 1u);
    for (int i = 0; i < 3; ++i) {
        EXPECT_FALSE(flights.join("\"a\"", [&](auto outcome) { landed.push_back(outcome); }));
    }
    auto outcome = std::make_shared<job_outcome>();
    outcome->bytes = {1, 2, 3};
    lead->land(outcome);
    ASSERT_EQ(landed.size(), 3u);
    for (const auto& o : landed) {
        EXPECT_EQ(o, outcome); // shared, not copied
    }
    EXPECT_EQ(flights.size(), 0u);
    // Once landed, the next identical scene leads a new flight.
    EXPECT_TRUE(flights.join("\"a\"", [](auto) {}));
}

TEST(RenderFlights, OtherScenesFlyApart) {
    render_flights flights;
    int landed_b = 0;
    auto lead_a = flights.join("\"a\"", [](auto) {});
    auto lead_b = flights.join("\"b\"", [](auto) {});
    ASSERT_TRUE(lead_a && lead_b);
    EXPECT_FALSE(flights.join("\"b\"", [&](auto outcome) {
        EXPECT_EQ(outcome, nullptr);
        ++landed_b;
    }));
    lead_a->land(std::make_shared<job_outcome>());
    EXPECT_EQ(landed_b, 0);
    lead_b->land(nullptr); // the leader ended without an outcome to share
    EXPECT_EQ(landed_b, 1);
    lead_b->land(nullptr); // landing twice is harmless
    EXPECT_EQ(landed_b, 1);
}

// The duty is held by the type: a lead that goes out of scope unlanded (a refused or dropped
// job) lands its flight with no outcome, and a lead moved from lands nothing.
TEST(RenderFlights, ALeadDestroyedUnlandedLandsWithNoOutcome) {
    render_flights flights;
    int landings = 0;
    std::optional<flight_lead> moved_to;
    {
        auto lead = flights.join("\"a\"", [](auto) {});
        ASSERT_TRUE(lead);
        EXPECT_FALSE(flights.join("\"a\"", [&](auto outcome) {
            EXPECT_EQ(outcome, nullptr);
            ++landings;
        }));
        moved_to.emplace(std::move(*lead));
    }
    EXPECT_EQ(landings, 0) << "the moved-from lead landed";
    moved_to.reset();
    EXPECT_EQ(landings, 1);
    EXPECT_EQ(flights.size(), 0u);
}

// A leader that gave up (its deadline) lands its flight; a follower then leads a new flight of
// the same scene. The first leader's job ending later must not land the second flight.
TEST(RenderFlights, AStaleLeadNeverLandsALaterFlightOfTheSameScene) {
    render_flights flights;
    auto first = flights.join("\"a\"", [](auto) {});
    ASSERT_TRUE(first);
    first->land(nullptr);
    auto second = flights.join("\"a\"", [](auto) {});
    ASSERT_TRUE(second);
    int landings = 0;
    EXPECT_FALSE(flights.join("\"a\"", [&](auto) { ++landings; }));
    first->land(std::make_shared<job_outcome>());
    first.reset();
    EXPECT_EQ(landings, 0);
    EXPECT_EQ(flights.size(), 1u);
    second.reset();
    EXPECT_EQ(landings, 1);
}

// A landing that joins again (a follower that renders for itself after a null outcome) must
// not deadlock: landings run outside the lock.
TEST(RenderFlights, ALandingMayJoinAgain) {
    render_flights flights;
    std::optional<flight_lead> led_again;
    auto lead = flights.join("\"a\"", [](auto) {});
    EXPECT_FALSE(flights.join("\"a\"", [&](auto) {
        if (auto again = flights.join("\"a\"", {})) {
            led_again.emplace(std::move(*again));
        }
    }));
    lead->land(nullptr);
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
                    if (auto lead = flights.join("\"k\"", [&](auto) { ++landings; })) {
                        ++leaders;
                        lead->land(nullptr);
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
