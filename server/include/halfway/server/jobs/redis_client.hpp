#pragma once

// A small, synchronous, move-only C++ face for hiredis (Debian's libhiredis, 0.14): one
// connection, its replies, the redis:// URL. Blocking by design: callers run it on the parse
// pool or on the job store's own thread, never on the I/O thread (redis_job_service.hpp).

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

struct redisContext;
struct redisReply;

namespace halfway::server {

// Where the shared job store is: redis://[[USER]:PASSWORD@]HOST[:PORT][/DB].
struct redis_endpoint {
    std::string host;
    std::uint16_t port = 6379;
    unsigned database = 0;
    std::string user;     // Redis 6 ACL user; empty: the default user
    std::string password; // empty: no AUTH
    // The URL without its password, for logs, /readyz and /v1/info.
    std::string display() const;
};

struct redis_endpoint_parse {
    std::optional<redis_endpoint> endpoint;
    std::string error; // a sentence, when endpoint is empty
};
redis_endpoint_parse parse_redis_url(std::string_view url);

// A connection that failed (refused, reset, timed out) or a reply that is not what the protocol
// promised. Either way the connection is not used again.
class redis_error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// A non-owning look at one reply or one element of an array reply.
class redis_value {
public:
    explicit redis_value(const redisReply* raw) : raw_(raw) {}
    bool is_nil() const;
    bool is_error() const;
    bool is_array() const;
    bool is_integer() const;
    // STRING, STATUS and ERROR replies; "" for the others.
    std::string_view text() const;
    long long integer() const; // INTEGER replies; a STRING is parsed; throws redis_error else
    std::size_t size() const;  // elements of an ARRAY; 0 for the others
    redis_value operator[](std::size_t index) const; // throws redis_error past the end
    // A STRING, or nullopt for NIL (an HMGET of a field that is not there).
    std::optional<std::string> optional_text() const;

private:
    const redisReply* raw_;
};

// Owns one reply tree (freeReplyObject).
class redis_reply {
public:
    redis_reply() = default;
    explicit redis_reply(redisReply* raw);
    redis_value value() const;
    // The reply is a Redis error (-ERR ...): throws redis_error with its text.
    const redis_reply& expect_ok(std::string_view what) const&;
    redis_reply expect_ok(std::string_view what) &&;

private:
    struct deleter {
        void operator()(redisReply* raw) const;
    };
    std::unique_ptr<redisReply, deleter> raw_;
};

// One connection (redisContext), its timeouts applied to connect, every send and every reply.
// Every round trip is reported to `observe` (milliseconds, whether it worked).
class redis_connection {
public:
    using observer = std::function<void(double ms, bool ok)>;

    // Connects, authenticates and selects the database; throws redis_error with the reason.
    static redis_connection open(const redis_endpoint& where, std::chrono::milliseconds timeout,
                                 observer observe);

    redis_connection() = default;
    redis_connection(redis_connection&&) noexcept = default;
    redis_connection& operator=(redis_connection&&) noexcept = default;
    redis_connection(const redis_connection&) = delete;
    redis_connection& operator=(const redis_connection&) = delete;
    ~redis_connection() = default;

    explicit operator bool() const { return context_ != nullptr; }

    // One command, one round trip. A Redis error reply is returned (value().is_error()); a
    // failed or timed-out connection throws redis_error and this connection is closed.
    redis_reply command(const std::vector<std::string_view>& arguments);
    // Several commands in one round trip (pipelined); the replies in order.
    std::vector<redis_reply> pipeline(const std::vector<std::vector<std::string_view>>& commands);
    // The read timeout from now on (a blocking XREADGROUP needs its block time on top).
    void set_timeout(std::chrono::milliseconds timeout);

private:
    struct deleter {
        void operator()(redisContext* context) const;
    };
    void append(const std::vector<std::string_view>& arguments);
    redis_reply read_reply();
    [[noreturn]] void fail(std::string_view what);

    std::unique_ptr<redisContext, deleter> context_;
    observer observe_;
};

} // namespace halfway::server
