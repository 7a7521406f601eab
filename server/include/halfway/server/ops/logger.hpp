#pragma once

// halfwayd's log on stderr (docs/daemon.md, "Logs"): every line the daemon writes about itself
// and its requests goes through log_event, so the format lives here and nowhere else.
// --log-format text (the default): "TIME MESSAGE", the message as a person reads it; --log-format
// json: one JSON object per line, {"time", "level", "event", "message", ...fields}.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <variant>

namespace halfway::server {

enum class log_format { text, json };
enum class log_level { info, warning, error };

// "text" or "json"; nullopt for anything else.
std::optional<log_format> parse_log_format(std::string_view name);
std::string_view to_string(log_format format);
std::string_view to_string(log_level level);

// One named value of a JSON line ("status": 200). A text line shows only the message, which
// says the same in words.
// A null value: a field that has none for this line (no Halfway-Cache on a 404).
struct log_field {
    std::string_view key;
    std::variant<std::string_view, std::int64_t, double, std::nullptr_t> value;
};

// Set once at start, before any thread that logs (the format is read without a lock).
void set_log_format(log_format format);
log_format current_log_format();

// RFC 3339 in UTC with milliseconds: "2026-12-18T06:13:00.042Z".
std::string rfc3339_utc(std::chrono::system_clock::time_point when);

// The line (with its "\n") of one event in `format`: `event` is a stable snake_case name
// ("request", "draining"), `message` the text line's words.
std::string format_log_line(log_format format, std::chrono::system_clock::time_point when,
                            log_level level, std::string_view event, std::string_view message,
                            std::initializer_list<log_field> fields = {});

// Writes the line of one event, now, in the configured format, with one write to stderr so
// that lines of different threads never interleave.
void log_event(log_level level, std::string_view event, std::string_view message,
               std::initializer_list<log_field> fields = {});

} // namespace halfway::server
