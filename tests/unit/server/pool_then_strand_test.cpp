// on_pool_then_strand: the work runs on the pool, never on the strand's thread; the finish runs
// on the strand with the work's result moved across (a move-only result compiles and arrives).

#include <halfway/server/http/pool_then_strand.hpp>

#include <gtest/gtest.h>

#include <memory>
#include <thread>

namespace {

using namespace halfway::server;

TEST(PoolThenStrand, WorkRunsOnThePoolAndFinishOnTheStrand) {
    net::io_context io;
    net::thread_pool pool(1);
    auto strand = net::make_strand(io);
    std::thread::id work_thread;
    std::thread::id finish_thread;
    bool finished_in_strand = false;
    std::unique_ptr<int> delivered;
    on_pool_then_strand(
        pool, strand,
        [&] {
            work_thread = std::this_thread::get_id();
            return std::make_unique<int>(42);
        },
        [&](std::unique_ptr<int> result) {
            finish_thread = std::this_thread::get_id();
            finished_in_strand = strand.running_in_this_thread();
            delivered = std::move(result);
        });
    // The finish is posted to the strand: it runs only when the strand's context runs.
    pool.join();
    EXPECT_EQ(delivered, nullptr);
    io.run();
    ASSERT_NE(delivered, nullptr);
    EXPECT_EQ(*delivered, 42);
    EXPECT_NE(work_thread, std::this_thread::get_id());
    EXPECT_EQ(finish_thread, std::this_thread::get_id());
    EXPECT_TRUE(finished_in_strand);
}

} // namespace
