// The byte-budget LRU every cache is built on (protocol/byte_budget_lru.hpp): the order of
// eviction and what refreshes it, the two rules for an entry larger than the whole budget, a
// budget of 0, erase, the bytes it adds up, what on_evict sees, and lookups that build no key.

#include <halfway/protocol/byte_budget_lru.hpp>

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace {

namespace protocol = halfway::protocol;
using protocol::oversized_entry;

using string_lru = protocol::byte_budget_lru<std::string, int, protocol::string_hash>;

// What an on_evict saw, in order, and what the container held while it looked.
struct eviction_log {
    std::vector<std::pair<std::string, int>> evicted;
    std::vector<std::size_t> sizes_seen;
    const string_lru* lru = nullptr;

    auto recorder() {
        return [this](const std::string& key, int& value) {
            evicted.emplace_back(key, value);
            sizes_seen.push_back(lru->size());
        };
    }
};

TEST(ByteBudgetLru, EvictsTheLeastRecentlyUsedFirstUntilTheNewEntryFits) {
    string_lru lru(100);
    EXPECT_TRUE(lru.insert("a", 1, 40));
    EXPECT_TRUE(lru.insert("b", 2, 40));
    EXPECT_TRUE(lru.insert("c", 3, 20));
    EXPECT_EQ(lru.bytes(), 100u);
    EXPECT_TRUE(lru.insert("d", 4, 50)); // evicts a (40), then b (40): 20 + 50 fits
    EXPECT_EQ(lru.find("a"), nullptr);
    EXPECT_EQ(lru.find("b"), nullptr);
    ASSERT_NE(lru.find("c"), nullptr);
    ASSERT_NE(lru.find("d"), nullptr);
    EXPECT_EQ(*lru.find("d"), 4);
    EXPECT_EQ(lru.size(), 2u);
    EXPECT_EQ(lru.bytes(), 70u);
}

TEST(ByteBudgetLru, FindRefreshesTheOrderOfUse) {
    string_lru lru(100);
    lru.insert("a", 1, 50);
    lru.insert("b", 2, 50);
    ASSERT_NE(lru.find("a"), nullptr); // b is now the least recently used
    lru.insert("c", 3, 50);
    EXPECT_NE(lru.find("a"), nullptr);
    EXPECT_EQ(lru.find("b"), nullptr);
    EXPECT_NE(lru.find("c"), nullptr);
}

TEST(ByteBudgetLru, FindGivesAValueThatCanBeChangedInPlace) {
    string_lru lru(100);
    lru.insert("a", 1, 10);
    *lru.find("a") = 7;
    EXPECT_EQ(*lru.find("a"), 7);
}

TEST(ByteBudgetLru, InsertOfAHeldKeyChangesNothingNotEvenTheOrder) {
    string_lru lru(100);
    lru.insert("a", 1, 50);
    lru.insert("b", 2, 50);
    EXPECT_FALSE(lru.insert("a", 9, 10));
    EXPECT_EQ(lru.bytes(), 100u);
    lru.insert("c", 3, 50); // a is still the least recently used
    EXPECT_EQ(lru.find("a"), nullptr);
    ASSERT_NE(lru.find("b"), nullptr);
    EXPECT_EQ(*lru.find("b"), 2);
}

TEST(ByteBudgetLru, AnEntryLargerThanTheBudgetIsRefusedAndEvictsNothing) {
    string_lru lru(100);
    lru.insert("a", 1, 60);
    EXPECT_FALSE(lru.insert("big", 2, 101));
    EXPECT_EQ(lru.find("big"), nullptr);
    EXPECT_NE(lru.find("a"), nullptr);
    EXPECT_EQ(lru.bytes(), 60u);
    EXPECT_TRUE(lru.insert("exact", 3, 40)); // exactly the budget left
    EXPECT_EQ(lru.bytes(), 100u);
    EXPECT_EQ(lru.size(), 2u);
}

TEST(ByteBudgetLru, AnEntryLargerThanTheBudgetCanBeKeptAlone) {
    string_lru lru(100, oversized_entry::keep_alone);
    eviction_log log;
    log.lru = &lru;
    lru.insert("a", 1, 30);
    lru.insert("b", 2, 30);
    EXPECT_TRUE(lru.insert("big", 3, 150, log.recorder()));
    EXPECT_EQ(log.evicted, (std::vector<std::pair<std::string, int>>{{"a", 1}, {"b", 2}}));
    EXPECT_EQ(lru.size(), 1u);
    EXPECT_EQ(lru.bytes(), 150u);
    EXPECT_TRUE(lru.insert("c", 4, 10)); // the oversized one goes first to make room
    EXPECT_EQ(lru.find("big"), nullptr);
    EXPECT_EQ(lru.bytes(), 10u);
}

TEST(ByteBudgetLru, ABudgetOfZeroKeepsNothingUnderRefuse) {
    string_lru lru(0);
    EXPECT_FALSE(lru.insert("a", 1, 10));
    EXPECT_FALSE(lru.insert("empty", 2, 0));
    EXPECT_EQ(lru.size(), 0u);
    EXPECT_EQ(lru.bytes(), 0u);
    EXPECT_EQ(lru.find("a"), nullptr);
}

TEST(ByteBudgetLru, ABudgetOfZeroKeepsOnlyTheLatestUnderKeepAlone) {
    string_lru lru(0, oversized_entry::keep_alone);
    EXPECT_TRUE(lru.insert("a", 1, 10));
    EXPECT_TRUE(lru.insert("b", 2, 10));
    EXPECT_EQ(lru.find("a"), nullptr);
    EXPECT_NE(lru.find("b"), nullptr);
    EXPECT_EQ(lru.bytes(), 10u);
}

TEST(ByteBudgetLru, EraseGivesTheValueBackAndFreesItsBytes) {
    string_lru lru(100);
    lru.insert("a", 1, 30);
    lru.insert("b", 2, 40);
    EXPECT_EQ(lru.erase("a"), 1);
    EXPECT_EQ(lru.erase("a"), std::nullopt);
    EXPECT_EQ(lru.bytes(), 40u);
    EXPECT_EQ(lru.size(), 1u);
    EXPECT_TRUE(lru.insert("c", 3, 60)); // fits beside b without evicting it
    EXPECT_NE(lru.find("b"), nullptr);
    EXPECT_EQ(lru.bytes(), 100u);
}

TEST(ByteBudgetLru, ClearEmptiesIt) {
    string_lru lru(100);
    lru.insert("a", 1, 30);
    lru.insert("b", 2, 40);
    lru.clear();
    EXPECT_EQ(lru.size(), 0u);
    EXPECT_EQ(lru.bytes(), 0u);
    EXPECT_EQ(lru.find("a"), nullptr);
    EXPECT_TRUE(lru.insert("a", 3, 100));
}

TEST(ByteBudgetLru, OnEvictSeesEachEntryInOrderAfterItLeft) {
    string_lru lru(100);
    eviction_log log;
    log.lru = &lru;
    lru.insert("a", 1, 25);
    lru.insert("b", 2, 25);
    lru.insert("c", 3, 25);
    lru.insert("d", 4, 25);
    EXPECT_TRUE(lru.insert("e", 5, 60, log.recorder()));
    EXPECT_EQ(log.evicted,
              (std::vector<std::pair<std::string, int>>{{"a", 1}, {"b", 2}, {"c", 3}}));
    EXPECT_EQ(log.sizes_seen, (std::vector<std::size_t>{3, 2, 1}));
    EXPECT_EQ(lru.bytes(), 85u);
}

TEST(ByteBudgetLru, OnEvictReleasesAMoveOnlyValue) {
    protocol::byte_budget_lru<int, std::unique_ptr<int>> lru(10);
    lru.insert(1, std::make_unique<int>(11), 6);
    std::vector<int> released;
    lru.insert(2, std::make_unique<int>(22), 6, [&](const int& key, std::unique_ptr<int>& value) {
        released.push_back(key);
        released.push_back(*value);
        value.reset();
    });
    EXPECT_EQ(released, (std::vector<int>{1, 11}));
    ASSERT_NE(lru.find(2), nullptr);
    EXPECT_EQ(**lru.find(2), 22);
}

// A key that counts how often one is built, looked up by a view of it.
int keys_built = 0;

struct named_view {
    std::string_view name;
};
struct named_key {
    std::string name;
    explicit named_key(named_view view) : name(view.name) { ++keys_built; }
    operator named_view() const { return {name}; }
};
struct named_hash {
    using is_transparent = void;
    std::size_t operator()(named_view key) const { return std::hash<std::string_view>{}(key.name); }
};
struct named_eq {
    using is_transparent = void;
    bool operator()(named_view a, named_view b) const { return a.name == b.name; }
};

TEST(ByteBudgetLru, LooksUpByAViewWithoutBuildingAKey) {
    protocol::byte_budget_lru<named_key, int, named_hash, named_eq> lru(100);
    keys_built = 0;
    EXPECT_TRUE(lru.insert(named_view{"mesh"}, 1, 10));
    EXPECT_EQ(keys_built, 1);
    EXPECT_FALSE(lru.insert(named_view{"mesh"}, 2, 10)); // held: no key built
    ASSERT_NE(lru.find(named_view{"mesh"}), nullptr);
    EXPECT_EQ(lru.find(named_view{"other"}), nullptr);
    EXPECT_EQ(lru.erase(named_view{"mesh"}), 1);
    EXPECT_EQ(keys_built, 1);
}

TEST(ByteBudgetLru, AStringKeyIsFoundByAStringView) {
    string_lru lru(100);
    const std::string key = "sha256:abc";
    lru.insert(key, 1, 10);
    const std::string_view view = key;
    ASSERT_NE(lru.find(view), nullptr);
    EXPECT_EQ(lru.erase(view.substr(0, 6)), std::nullopt);
    EXPECT_EQ(lru.erase(view), 1);
}

} // namespace
