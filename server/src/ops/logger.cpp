#include <halfway/server/ops/logger.hpp>

#include <nlohmann/json.hpp>

#include <atomic>
#include <cstdio>
#include <ctime>
#include <iostream>

namespace halfway::server {

namespace {

std::atomic<log_format> configured_format{log_format::text};

} // namespace

std::optional<log_format> parse_log_format(std::string_view name) {
    if (name == "text") {
        return log_format::text;
    }
    if (name == "json") {
        return log_format::json;
    }
    return std::nullopt;
}

std::string_view to_string(log_format format) {
    switch (format) {
    case log_format::text:
        return "text";
    case log_format::json:
        return "json";
    }
    return "text";
}

std::string_view to_string(log_level level) {
    switch (level) {
    case log_level::info:
        return "info";
    case log_level::warning:
        return "warning";
    case log_level::error:
        return "error";
    }
    return "info";
}

void set_log_format(log_format format) {
    configured_format.store(format, std::memory_order_relaxed);
}

log_format current_log_format() {
    return configured_format.load(std::memory_order_relaxed);
}

std::string rfc3339_utc(std::chrono::system_clock::time_point when) {
    const auto since_epoch = when.time_since_epoch();
    const auto seconds = std::chrono::floor<std::chrono::seconds>(since_epoch);
    const auto milliseconds =
        std::chrono::duration_cast<std::chrono::milliseconds>(since_epoch - seconds).count();
    const std::time_t whole = static_cast<std::time_t>(seconds.count());
    std::tm utc{};
    gmtime_r(&whole, &utc);
    char text[96]; // room for any int the fields could hold, so no truncation is possible
    std::snprintf(text, sizeof text, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", utc.tm_year + 1900,
                  utc.tm_mon + 1, utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec,
                  static_cast<int>(milliseconds));
    return text;
}

std::string format_log_line(log_format format, std::chrono::system_clock::time_point when,
                            log_level level, std::string_view event, std::string_view message,
                            std::initializer_list<log_field> fields) {
    if (format == log_format::text) {
        return rfc3339_utc(when) + " " + std::string(message) + "\n";
    }
    nlohmann::ordered_json line;
    line["time"] = rfc3339_utc(when);
    line["level"] = to_string(level);
    line["event"] = event;
    line["message"] = message;
    for (const auto& field : fields) {
        std::visit([&](const auto& value) { line[std::string(field.key)] = value; }, field.value);
    }
    // A request path is the client's bytes: invalid UTF-8 becomes U+FFFD, not an exception.
    return line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

void log_event(log_level level, std::string_view event, std::string_view message,
               std::initializer_list<log_field> fields) {
    std::cerr << format_log_line(current_log_format(), std::chrono::system_clock::now(), level,
                                 event, message, fields)
              << std::flush;
}

} // namespace halfway::server
