// transport_budget: the connection slots and request-body bytes that every connection of a
// listener shares, each given back by RAII however its holder ends.

#include <halfway/server/http/http_session.hpp>

#include <gtest/gtest.h>

#include <optional>
#include <vector>

namespace halfway::server {
namespace {

// Hears of admitted and ended connections, as the /metrics gauge does.
class counting_handler : public request_handler {
public:
    mutable int connections = 0;
    std::string next_request_id() const override { return "id"; }
    bool draining() const override { return false; }
    std::optional<refusal> screen(const http_request&) const override { return std::nullopt; }
    void handle(exchange_ptr) const override {}
    void answered(std::string_view, unsigned, double) const override {}
    void connections_changed(int change) const override { connections += change; }
};

TEST(TransportBudget, ConnectionSlotsUpToTheLimitAndBackOnDestruction) {
    const auto handler = std::make_shared<counting_handler>();
    const auto budget = std::make_shared<transport_budget>(3, 100, handler);
    std::vector<transport_budget::connection_slot> held;
    for (int i = 0; i < 3; ++i) {
        auto slot = budget->try_admit_connection();
        ASSERT_TRUE(slot.has_value()) << i;
        held.push_back(std::move(*slot));
    }
    EXPECT_EQ(budget->connections(), 3u);
    EXPECT_EQ(handler->connections, 3);
    EXPECT_FALSE(budget->try_admit_connection().has_value()) << "a 4th past 3";
    EXPECT_EQ(handler->connections, 3) << "a refused connection is not counted";

    held.pop_back();
    EXPECT_EQ(budget->connections(), 2u);
    EXPECT_EQ(handler->connections, 2);
    // A moved-from slot gives nothing back twice.
    auto again = budget->try_admit_connection();
    ASSERT_TRUE(again.has_value());
    std::optional<transport_budget::connection_slot> moved(std::move(*again));
    again.reset();
    EXPECT_EQ(budget->connections(), 3u);
    moved.reset();
    held.clear();
    EXPECT_EQ(budget->connections(), 0u);
    EXPECT_EQ(handler->connections, 0);
}

TEST(TransportBudget, BodyBytesAreReservedAgainstTheBudgetAndReleased) {
    const auto budget = std::make_shared<transport_budget>(10, 100, nullptr);
    {
        transport_budget::body_reservation first(budget);
        EXPECT_TRUE(first.grow(60));
        transport_budget::body_reservation second(budget);
        EXPECT_FALSE(second.grow(41)) << "60 + 41 passes 100";
        EXPECT_EQ(second.bytes(), 0u) << "a refused grow takes nothing";
        EXPECT_TRUE(second.grow(40));
        EXPECT_EQ(budget->inflight_body_bytes(), 100u);
        EXPECT_FALSE(first.grow(1));
        first.release();
        EXPECT_EQ(budget->inflight_body_bytes(), 40u);
        EXPECT_TRUE(first.grow(30)); // a released reservation can be used again
        EXPECT_TRUE(first.grow(30)); // and grows chunk by chunk
        EXPECT_EQ(first.bytes(), 60u);
    }
    EXPECT_EQ(budget->inflight_body_bytes(), 0u) << "destruction gives everything back";
    transport_budget::body_reservation huge(budget);
    EXPECT_FALSE(huge.grow(~std::uint64_t{0})) << "no overflow past the budget";
    EXPECT_EQ(budget->inflight_body_bytes(), 0u);
}

} // namespace
} // namespace halfway::server
