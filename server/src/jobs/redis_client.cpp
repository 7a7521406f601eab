#include <halfway/server/jobs/redis_client.hpp>
#include <halfway/server/ops/clock.hpp>

#include <charconv>
#include <hiredis/hiredis.h>
#include <sys/time.h>

namespace halfway::server {

namespace {

timeval to_timeval(std::chrono::milliseconds timeout) {
    timeval tv{};
    tv.tv_sec = static_cast<decltype(tv.tv_sec)>(timeout.count() / 1000);
    tv.tv_usec = static_cast<decltype(tv.tv_usec)>((timeout.count() % 1000) * 1000);
    return tv;
}

template <typename Number>
bool parse_whole(std::string_view text, Number& out) {
    if (text.empty()) {
        return false;
    }
    const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), out);
    return error == std::errc{} && end == text.data() + text.size();
}

} // namespace

std::string redis_endpoint::display() const {
    std::string text = "redis://";
    if (!user.empty() || !password.empty()) {
        text += user + (password.empty() ? "" : ":***") + "@";
    }
    text += host.find(':') != std::string::npos ? "[" + host + "]" : host;
    text += ":" + std::to_string(port) + "/" + std::to_string(database);
    return text;
}

redis_endpoint_parse parse_redis_url(std::string_view url) {
    const auto refuse = [&](std::string why) {
        return redis_endpoint_parse{
            .endpoint = std::nullopt,
            .error = "'" + std::string(url) +
                     "' is not redis://[[USER]:PASSWORD@]HOST[:PORT][/DB]: " + std::move(why)};
    };
    constexpr std::string_view scheme = "redis://";
    if (url.substr(0, scheme.size()) != scheme) {
        return refuse("it must start with redis:// (rediss://, unix sockets and Redis Cluster are "
                      "not supported)");
    }
    std::string_view rest = url.substr(scheme.size());
    const auto slash = rest.find('/');
    std::string_view authority = rest.substr(0, slash);
    std::string_view path = slash == std::string_view::npos ? "" : rest.substr(slash + 1);
    redis_endpoint endpoint;
    if (const auto at = authority.rfind('@'); at != std::string_view::npos) {
        const std::string_view userinfo = authority.substr(0, at);
        authority = authority.substr(at + 1);
        const auto colon = userinfo.find(':');
        endpoint.user = std::string(userinfo.substr(0, colon));
        if (colon != std::string_view::npos) {
            endpoint.password = std::string(userinfo.substr(colon + 1));
        }
        if (endpoint.password.empty()) {
            return refuse("the part before '@' must hold a password (USER:PASSWORD or :PASSWORD)");
        }
    }
    std::string_view port_text;
    if (!authority.empty() && authority.front() == '[') {
        const auto close = authority.find(']');
        if (close == std::string_view::npos) {
            return refuse("an IPv6 address needs its closing ']'");
        }
        endpoint.host = std::string(authority.substr(1, close - 1));
        const std::string_view after = authority.substr(close + 1);
        if (!after.empty() && after.front() != ':') {
            return refuse("only ':PORT' may follow ']'");
        }
        port_text = after.empty() ? "" : after.substr(1);
        if (after == ":") {
            return refuse("the port after ':' is missing");
        }
    } else {
        const auto colon = authority.find(':');
        endpoint.host = std::string(authority.substr(0, colon));
        if (colon != std::string_view::npos) {
            port_text = authority.substr(colon + 1);
            if (port_text.empty()) {
                return refuse("the port after ':' is missing");
            }
        }
    }
    if (endpoint.host.empty()) {
        return refuse("the host is missing");
    }
    if (!port_text.empty()) {
        unsigned port = 0;
        if (!parse_whole(port_text, port) || port == 0 || port > 65535) {
            return refuse("the port must be a number from 1 to 65535, got '" +
                          std::string(port_text) + "'");
        }
        endpoint.port = static_cast<std::uint16_t>(port);
    }
    if (!path.empty()) {
        // Redis numbers its databases from 0; a server's `databases` setting (16 by default)
        // says how many it has, which it checks at SELECT.
        if (!parse_whole(path, endpoint.database) || endpoint.database > 1'000'000) {
            return refuse("the database after '/' must be a number from 0, got '" +
                          std::string(path) + "'");
        }
    }
    return {.endpoint = std::move(endpoint), .error = {}};
}

bool redis_value::is_nil() const {
    return raw_->type == REDIS_REPLY_NIL;
}
bool redis_value::is_error() const {
    return raw_->type == REDIS_REPLY_ERROR;
}
bool redis_value::is_array() const {
    return raw_->type == REDIS_REPLY_ARRAY;
}
bool redis_value::is_integer() const {
    return raw_->type == REDIS_REPLY_INTEGER;
}

std::string_view redis_value::text() const {
    switch (raw_->type) {
    case REDIS_REPLY_STRING:
    case REDIS_REPLY_STATUS:
    case REDIS_REPLY_ERROR:
        return {raw_->str, raw_->len};
    default:
        return {};
    }
}

long long redis_value::integer() const {
    if (raw_->type == REDIS_REPLY_INTEGER) {
        return raw_->integer;
    }
    long long value = 0;
    if (raw_->type == REDIS_REPLY_STRING && parse_whole(text(), value)) {
        return value;
    }
    throw redis_error("Redis answered '" + std::string(text().substr(0, 80)) +
                      "' where a number was expected");
}

std::size_t redis_value::size() const {
    return raw_->type == REDIS_REPLY_ARRAY ? raw_->elements : 0;
}

redis_value redis_value::operator[](std::size_t index) const {
    if (index >= size()) {
        throw redis_error("Redis answered an array of " + std::to_string(size()) +
                          " elements where element " + std::to_string(index) + " was expected");
    }
    return redis_value(raw_->element[index]);
}

std::optional<std::string> redis_value::optional_text() const {
    if (is_nil()) {
        return std::nullopt;
    }
    return std::string(text());
}

redis_reply::redis_reply(redisReply* raw) : raw_(raw) {}

void redis_reply::deleter::operator()(redisReply* raw) const {
    freeReplyObject(raw);
}

redis_value redis_reply::value() const {
    if (!raw_) {
        throw redis_error("no reply");
    }
    return redis_value(raw_.get());
}

const redis_reply& redis_reply::expect_ok(std::string_view what) const& {
    if (value().is_error()) {
        throw redis_error(std::string(what) + ": " + std::string(value().text()));
    }
    return *this;
}

redis_reply redis_reply::expect_ok(std::string_view what) && {
    static_cast<const redis_reply&>(*this).expect_ok(what);
    return std::move(*this);
}

void redis_connection::deleter::operator()(redisContext* context) const {
    redisFree(context);
}

redis_connection redis_connection::open(const redis_endpoint& where,
                                        std::chrono::milliseconds timeout, observer observe) {
    redis_connection connection;
    connection.observe_ = std::move(observe);
    const auto started = std::chrono::steady_clock::now();
    connection.context_.reset(
        redisConnectWithTimeout(where.host.c_str(), where.port, to_timeval(timeout)));
    if (!connection.context_) {
        throw redis_error("connecting to " + where.display() + ": out of memory");
    }
    if (connection.context_->err != 0) {
        const std::string why = connection.context_->errstr;
        connection.context_.reset();
        if (connection.observe_) {
            connection.observe_(milliseconds_since(started), false);
        }
        throw redis_error("connecting to " + where.display() + ": " + why);
    }
    connection.set_timeout(timeout);
    std::vector<std::vector<std::string_view>> setup;
    if (!where.password.empty()) {
        if (where.user.empty()) {
            setup.push_back({"AUTH", where.password});
        } else {
            setup.push_back({"AUTH", where.user, where.password});
        }
    }
    const std::string database = std::to_string(where.database);
    if (where.database != 0) {
        setup.push_back({"SELECT", database});
    }
    if (!setup.empty()) {
        for (const auto& reply : connection.pipeline(setup)) {
            reply.expect_ok("connecting to " + where.display());
        }
    }
    return connection;
}

void redis_connection::set_timeout(std::chrono::milliseconds timeout) {
    if (context_ && redisSetTimeout(context_.get(), to_timeval(timeout)) != REDIS_OK) {
        fail("setting the timeout");
    }
}

void redis_connection::fail(std::string_view what) {
    std::string why = context_ && context_->err != 0 ? context_->errstr : "the connection failed";
    if (context_ && context_->err == REDIS_ERR_IO && why.find("Resource temporarily") == 0) {
        why = "no answer within the timeout";
    }
    context_.reset();
    throw redis_error(std::string(what) + ": " + why);
}

void redis_connection::append(const std::vector<std::string_view>& arguments) {
    std::vector<const char*> pointers;
    std::vector<std::size_t> lengths;
    pointers.reserve(arguments.size());
    lengths.reserve(arguments.size());
    for (const auto argument : arguments) {
        pointers.push_back(argument.data());
        lengths.push_back(argument.size());
    }
    if (redisAppendCommandArgv(context_.get(), static_cast<int>(arguments.size()), pointers.data(),
                               lengths.data()) != REDIS_OK) {
        fail("sending a command");
    }
}

redis_reply redis_connection::read_reply() {
    void* raw = nullptr;
    if (redisGetReply(context_.get(), &raw) != REDIS_OK || raw == nullptr) {
        fail("reading a reply");
    }
    return redis_reply(static_cast<redisReply*>(raw));
}

redis_reply redis_connection::command(const std::vector<std::string_view>& arguments) {
    auto replies = pipeline({arguments});
    return std::move(replies.front());
}

std::vector<redis_reply>
redis_connection::pipeline(const std::vector<std::vector<std::string_view>>& commands) {
    if (!context_) {
        throw redis_error("the connection is closed");
    }
    const auto started = std::chrono::steady_clock::now();
    const auto report = [&](bool ok) {
        if (observe_) {
            observe_(milliseconds_since(started), ok);
        }
    };
    std::vector<redis_reply> replies;
    try {
        for (const auto& arguments : commands) {
            append(arguments);
        }
        replies.reserve(commands.size());
        for (std::size_t i = 0; i < commands.size(); ++i) {
            replies.push_back(read_reply());
        }
    } catch (...) {
        report(false);
        throw;
    }
    report(true);
    return replies;
}

} // namespace halfway::server
