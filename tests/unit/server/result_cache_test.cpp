#include <halfway/server/jobs/result_cache.hpp>

#include <gtest/gtest.h>

namespace halfway::server {
namespace {

result_cache::entry image_of(std::size_t bytes) {
    return {std::make_shared<const std::string>(bytes, 'x'), "", ""};
}

std::uint64_t charge(const std::string& key, std::size_t bytes) {
    return bytes + key.size() + result_cache::entry_overhead_bytes;
}

TEST(ResultCache, FindsWhatWasInsertedByItsKey) {
    result_cache cache(1 << 20);
    EXPECT_FALSE(cache.find("\"a\""));
    cache.insert("\"a\"",
                 {std::make_shared<const std::string>("png"), "objects/0=8x4", "max=1, rms=0.5"});
    const auto hit = cache.find("\"a\"");
    ASSERT_TRUE(hit);
    EXPECT_EQ(*hit->image, "png");
    EXPECT_EQ(hit->tessellation, "objects/0=8x4");
    EXPECT_EQ(hit->shading_error, "max=1, rms=0.5");
    EXPECT_FALSE(cache.find("\"b\""));
    EXPECT_EQ(cache.bytes(), charge("\"a\"", 3));
}

TEST(ResultCache, EvictsTheLeastRecentlyUsedPastTheBudget) {
    result_cache cache(3 * charge("k0", 1000));
    for (const char* key : {"k0", "k1", "k2"}) {
        cache.insert(key, image_of(1000));
    }
    ASSERT_TRUE(cache.find("k0")); // k1 is now the least recently used
    cache.insert("k3", image_of(1000));
    EXPECT_TRUE(cache.find("k0"));
    EXPECT_FALSE(cache.find("k1"));
    EXPECT_TRUE(cache.find("k2"));
    EXPECT_TRUE(cache.find("k3"));
    EXPECT_EQ(cache.size(), 3u);
    EXPECT_LE(cache.bytes(), 3 * charge("k0", 1000));
}

TEST(ResultCache, KeepsNothingLargerThanTheBudgetAndNothingWithNoBudget) {
    result_cache small(1000);
    small.insert("k", image_of(2000));
    EXPECT_FALSE(small.find("k"));
    EXPECT_EQ(small.bytes(), 0u);
    result_cache off(0);
    off.insert("k", image_of(1));
    EXPECT_FALSE(off.find("k"));
}

} // namespace
} // namespace halfway::server
