#include <halfway/protocol/build_version.hpp>
#include <halfway/server/ops/build_info.hpp>

namespace halfway::server {

std::string_view daemon_version() {
    return protocol::build_version();
}

std::string_view renderer_version() {
    return "halfway-" HALFWAY_VERSION;
}

} // namespace halfway::server
