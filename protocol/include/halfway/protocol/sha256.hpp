#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

namespace halfway::protocol {

// SHA-256 (FIPS 180-4), kept here so the protocol layer hashes canonical scenes without
// pulling a crypto library into every layer above it.
std::array<std::uint8_t, 32> sha256(std::string_view data);
std::string sha256_hex(std::string_view data);

} // namespace halfway::protocol
