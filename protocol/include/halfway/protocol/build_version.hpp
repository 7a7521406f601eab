#pragma once

#include <string_view>

namespace halfway::protocol {

// What `halfway --version`, `halfwayd --version`, GET /v1/info and halfway_build_info report:
// the project version with git's description at configure time as build metadata
// (cmake/halfway_version.cmake). Defined in one generated source, so that a new description
// recompiles that file alone.
std::string_view build_version();

} // namespace halfway::protocol
