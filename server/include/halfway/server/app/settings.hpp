#pragma once

#include <halfway/server/app/server_config.hpp>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdint>
#include <ostream>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace halfway::server {

// Where a row's value lives: a member of server_config, or a member of one of its members (the
// transport's, the workers'), found in a configuration being set or in one being read.
template <typename T>
struct setting_place {
    T& (*to)(server_config&);
    const T& (*from)(const server_config&);
};

// The kinds of value a setting takes, each with its own parser. A text a row refuses is an
// error sentence in the words --help users already know ("'x' is not a number >= 1").
namespace setting_kind {

// A whole number from `min` to the largest its place holds: a count, bytes, a port.
struct whole_number {
    std::variant<setting_place<std::uint16_t>, setting_place<std::uint32_t>,
                 setting_place<std::uint64_t>, setting_place<int>>
        place;
    std::uint64_t min = 0;
};

// A whole number of milliseconds from `min` to `max`.
struct milliseconds {
    setting_place<std::chrono::milliseconds> place;
    std::uint64_t min = 1;
    std::uint64_t max = UINT64_MAX;
};

// Predicted milliseconds of work, `min` or more; shown rounded.
struct cost_ms {
    setting_place<double> place;
    double min = 1;
};

// Any text, kept as given.
struct text {
    setting_place<std::string> place;
};

// A folder, kept canonical (every symlink resolved): each request's resolved path is compared
// with it.
struct folder {
    setting_place<std::string> place;
};

// true, false, 1 or 0; the flag alone means true.
struct boolean {
    setting_place<bool> place;
};

// A log format by its name, text or json.
struct log_format_name {
    setting_place<log_format> place;
};

// Any text; each flag (and the environment) adds one more.
struct repeated_text {
    setting_place<std::vector<std::string>> place;
};

// One of protocol::limits, by its name in protocol::limit_fields().
struct limit {
    std::string_view name;
};

} // namespace setting_kind

using setting_value =
    std::variant<setting_kind::whole_number, setting_kind::milliseconds, setting_kind::cost_ms,
                 setting_kind::text, setting_kind::folder, setting_kind::boolean,
                 setting_kind::log_format_name, setting_kind::repeated_text, setting_kind::limit>;

// One setting of halfwayd: the flag --FLAG=VALUE (or --FLAG VALUE) and the environment
// variable HALFWAY_FLAG (in capitals, '-' as '_') both set it; a flag wins over the
// environment.
struct setting {
    std::string_view flag; // "max-header-bytes"
    std::string_view help; // one line of --help
    setting_value value;
    // The default as --help shows it where it is no value of the row's kind ("none",
    // "HOST-PID"); empty: the value of a default server_config.
    std::string_view shown_default = {};
    // The row's own check of a text before its kind parses it (a port's range, a CORS origin's
    // syntax): an error sentence, or "" (a text the kind refuses is left to the kind).
    std::string (*check)(std::string_view text) = nullptr;
    // Reported by /v1/info, under the flag's name with '_' for '-'.
    bool in_info = false;
};

// Every setting of halfwayd, in the order of --help: the daemon's own, then one per
// protocol::limit_fields() row. docs/daemon.md's table of flags lists the same rows
// (tests/unit/server/settings_test.cpp keeps the two in step).
std::span<const setting> daemon_settings();

// The row of --FLAG, or nullptr.
const setting* find_setting(std::string_view flag);

// "HALFWAY_MAX_HEADER_BYTES" for max-header-bytes.
std::string environment_variable(const setting& row);

// The default as --help shows it.
std::string default_text(const setting& row);

// A switch takes no following argument: --FLAG alone means --FLAG=true.
bool is_switch(const setting& row);

// Sets `row` in `config` from text (a flag's value or an environment variable's). Returns an
// error sentence, or "" on success.
std::string apply_setting(const setting& row, std::string_view text, server_config& config);

// Applies every row whose environment variable is set and not empty. Returns the first error
// as "HALFWAY_NAME: sentence", or "".
std::string apply_environment(server_config& config);

// One line per row, as --help lists them: "  --FLAG=VALUE  HELP (DEFAULT)".
void print_settings(std::ostream& out);

// The rows marked in_info with their values in `config`, for /v1/info.
nlohmann::json info_settings(const server_config& config);

} // namespace halfway::server
