#include <halfway/server/app/settings.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace halfway::server;

// One row of docs/daemon.md's table of flags: | `--FLAG` | `HALFWAY_FLAG` | DEFAULT | what |.
struct documented_flag {
    std::string environment;
    std::string default_text; // without the backticks
};

std::string without_backticks(std::string text) {
    std::erase(text, '`');
    return text;
}

std::string trimmed(const std::string& text) {
    const auto first = text.find_first_not_of(' ');
    const auto last = text.find_last_not_of(' ');
    return first == std::string::npos ? "" : text.substr(first, last - first + 1);
}

// The cells of a table row, split at '|' (the last, free-text cell may hold more of them).
std::vector<std::string> cells_of(const std::string& line) {
    std::vector<std::string> cells;
    std::stringstream row(line.substr(1));
    for (std::string cell; std::getline(row, cell, '|');) {
        cells.push_back(trimmed(cell));
    }
    return cells;
}

// The table under "## Flags and environment", by flag without its "--".
std::map<std::string, documented_flag> documented_flags() {
    std::ifstream file(HALFWAY_SOURCE_DIR "/docs/daemon.md");
    EXPECT_TRUE(file) << "docs/daemon.md is missing";
    std::map<std::string, documented_flag> flags;
    bool in_section = false;
    for (std::string line; std::getline(file, line);) {
        if (line.rfind("## ", 0) == 0) {
            in_section = line == "## Flags and environment";
            continue;
        }
        if (!in_section || line.rfind("| `--", 0) != 0) {
            continue;
        }
        const auto cells = cells_of(line);
        EXPECT_GE(cells.size(), 4u) << "docs/daemon.md: a short row: " << line;
        if (cells.size() < 4) {
            continue;
        }
        const std::string flag = without_backticks(cells[0]).substr(2);
        EXPECT_EQ(flags.count(flag), 0u) << "docs/daemon.md lists --" << flag << " twice";
        flags[flag] = {without_backticks(cells[1]), without_backticks(cells[2])};
    }
    EXPECT_FALSE(flags.empty()) << "docs/daemon.md: no table under '## Flags and environment'";
    return flags;
}

TEST(Settings, DocsTableListsEveryRowWithItsEnvironmentAndDefault) {
    const auto documented = documented_flags();
    for (const auto& row : daemon_settings()) {
        const std::string flag(row.flag);
        const auto found = documented.find(flag);
        if (found == documented.end()) {
            ADD_FAILURE() << "docs/daemon.md's table of flags has no row for --" << flag;
            continue;
        }
        EXPECT_EQ(found->second.environment, environment_variable(row)) << "--" << flag;
        EXPECT_EQ(found->second.default_text, default_text(row)) << "--" << flag;
    }
    for (const auto& [flag, doc] : documented) {
        EXPECT_NE(find_setting(flag), nullptr)
            << "docs/daemon.md lists --" << flag << ", which halfwayd does not take";
    }
}

TEST(Settings, FlagsAreUniqueAndNamedInLowerCaseWords) {
    std::set<std::string_view> seen;
    for (const auto& row : daemon_settings()) {
        EXPECT_TRUE(seen.insert(row.flag).second) << "--" << row.flag << " twice";
        EXPECT_EQ(row.flag.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789-"),
                  std::string_view::npos)
            << row.flag;
        EXPECT_FALSE(row.help.empty()) << row.flag;
    }
}

TEST(Settings, EnvironmentVariablesAreTheFlagsInCapitals) {
    EXPECT_EQ(environment_variable(*find_setting("port")), "HALFWAY_PORT");
    EXPECT_EQ(environment_variable(*find_setting("max-inflight-body-bytes")),
              "HALFWAY_MAX_INFLIGHT_BODY_BYTES");
    EXPECT_EQ(environment_variable(*find_setting("max-width")), "HALFWAY_MAX_WIDTH");
}

TEST(Settings, DefaultsAreShownAsHelpPrintsThem) {
    EXPECT_EQ(default_text(*find_setting("port")), "8080");
    EXPECT_EQ(default_text(*find_setting("workers")), "1 per 2 cores, at least 2, at most 8");
    EXPECT_EQ(default_text(*find_setting("idle-timeout-ms")), "30000");
    EXPECT_EQ(default_text(*find_setting("abort-on-hang")), "false");
    EXPECT_EQ(default_text(*find_setting("max-render-cost-ms")), "2000");
    EXPECT_EQ(default_text(*find_setting("log-format")), "text");
    EXPECT_EQ(default_text(*find_setting("max-shininess")), "1000000.0");
    std::ostringstream help;
    print_settings(help);
    EXPECT_NE(help.str().find("  --port=VALUE  TCP port; 0 picks an ephemeral one (8080)\n"),
              std::string::npos);
}

TEST(Settings, ValuesGoIntoTheEmbeddedTransportAndWorkerSettings) {
    server_config config;
    EXPECT_EQ(apply_setting(*find_setting("idle-timeout-ms"), "1500", config), "");
    EXPECT_EQ(config.transport.idle_timeout, std::chrono::milliseconds(1500));
    EXPECT_EQ(apply_setting(*find_setting("max-connections"), "7", config), "");
    EXPECT_EQ(config.transport.max_connections, 7u);
    EXPECT_EQ(apply_setting(*find_setting("egl-device"), "surfaceless", config), "");
    EXPECT_EQ(config.worker.context.device, "surfaceless");
    EXPECT_EQ(apply_setting(*find_setting("worker-nice"), "3", config), "");
    EXPECT_EQ(config.worker.nice_increment, 3);
    EXPECT_EQ(apply_setting(*find_setting("inject-complete-delay-ms"), "25", config), "");
    EXPECT_EQ(config.worker.faults.complete_delay, std::chrono::milliseconds(25));
    EXPECT_EQ(apply_setting(*find_setting("abort-on-hang"), "1", config), "");
    EXPECT_TRUE(config.worker.abort_on_hang);
    EXPECT_EQ(apply_setting(*find_setting("max-width"), "640", config), "");
    EXPECT_EQ(config.limits.max_width, 640u);
}

TEST(Settings, EachKindRefusesWhatItDidBefore) {
    server_config config;
    const auto refused = [&](std::string_view flag, std::string_view text) {
        return apply_setting(*find_setting(flag), text, config);
    };
    EXPECT_EQ(refused("port", "70000"), "port must be at most 65535");
    EXPECT_EQ(refused("port", "4294967296"), "'4294967296' is not a number >= 0");
    EXPECT_EQ(refused("workers", "0"), "'0' is not a number >= 1");
    EXPECT_EQ(refused("max-header-bytes", "4294967296"), "'4294967296' is not a number >= 1");
    EXPECT_EQ(refused("worker-nice", "20"), "'20' is past 19, the lowest priority");
    EXPECT_EQ(refused("worker-nice", "-1"), "'-1' is not a number >= 0");
    EXPECT_EQ(refused("header-timeout-ms", "0"), "'0' is not a number >= 1");
    EXPECT_EQ(refused("inject-complete-delay-ms", "4294967296"),
              "'4294967296' is not a number >= 0");
    EXPECT_EQ(refused("max-render-cost-ms", "0.5"), "'0.5' is not a number >= 1.000000");
    EXPECT_EQ(refused("abort-on-hang", "yes"), "'yes' is not true, false, 1 or 0");
    EXPECT_EQ(refused("log-format", "xml"), "must be text or json");
    EXPECT_EQ(refused("static", "/no/such/folder"), "'/no/such/folder' is not a folder");
    EXPECT_NE(refused("cors-origin", "example.com"), "");
    EXPECT_NE(refused("job-store", "http://localhost"), "");
    EXPECT_EQ(refused("job-store", ""), "");
    EXPECT_EQ(refused("max-width", "0"), "max_width: '0' must be positive");
}

TEST(Settings, StaticIsCanonicalAndCorsOriginRepeats) {
    server_config config;
    const auto folder = std::filesystem::temp_directory_path();
    EXPECT_EQ(apply_setting(*find_setting("static"), folder.string() + "/.", config), "");
    EXPECT_EQ(config.static_dir, std::filesystem::canonical(folder).string());
    EXPECT_EQ(apply_setting(*find_setting("cors-origin"), "https://a.example", config), "");
    EXPECT_EQ(apply_setting(*find_setting("cors-origin"), "*", config), "");
    EXPECT_EQ(config.cors_origins, (std::vector<std::string>{"https://a.example", "*"}));
    EXPECT_TRUE(is_switch(*find_setting("abort-on-hang")));
    EXPECT_FALSE(is_switch(*find_setting("port")));
}

TEST(Settings, InfoReportsTheAdmissionBounds) {
    server_config config;
    config.max_queued_bytes = 1234;
    const auto info = info_settings(config);
    EXPECT_EQ(info.size(), 3u);
    EXPECT_EQ(info.at("max_queued_bytes"), 1234);
    EXPECT_TRUE(info.at("max_render_cost_ms").is_number_float());
    EXPECT_EQ(info.at("max_render_cost_ms"), 2000.0);
    EXPECT_EQ(info.at("max_queued_cost_ms"), 60000.0);
}

} // namespace
