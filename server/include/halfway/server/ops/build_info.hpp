#pragma once

#include <string_view>

namespace halfway::server {

// The daemon's version: the project version and git describe at configure time
// (cmake/halfway_version.cmake); --version, /v1/info, the Server header and halfway_build_info
// report it.
std::string_view daemon_version();

// The renderer version that goes into every ETag (the project version alone): a change to what
// the renderer draws must change it, a commit that changes no pixel need not.
std::string_view renderer_version();

} // namespace halfway::server
