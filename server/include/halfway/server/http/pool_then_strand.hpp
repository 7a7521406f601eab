#pragma once

#include <halfway/server/http/net.hpp>

#include <utility>

namespace halfway::server {

// Runs `work()` on `pool` (a thread pool: parsing, hashing, a child process, a blocking round
// trip), then `finish(result)` on `strand` (a connection's executor), so that the I/O thread
// never runs work that grows with a request and a connection's state is only touched on its
// strand. `work` must not throw: it turns its own failures into its result. Its result is moved
// across, never copied.
template <class Pool, class Strand, class Work, class Finish>
void on_pool_then_strand(Pool& pool, Strand strand, Work work, Finish finish) {
    net::post(pool, [strand = std::move(strand), work = std::move(work),
                     finish = std::move(finish)]() mutable {
        auto result = work();
        net::post(strand, [result = std::move(result), finish = std::move(finish)]() mutable {
            finish(std::move(result));
        });
    });
}

} // namespace halfway::server
