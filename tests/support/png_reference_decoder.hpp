#pragma once

// An independent PNG decoder for checking encoders: it shares no code with renderer/ (zlib
// inflates; the chunk walk, the CRC check and the undoing of the five row filters are written
// here from the PNG specification). 8-bit, non-interlaced images of colour type 0 (grey),
// 2 (RGB), 4 (grey and alpha) or 6 (RGBA), which is all that halfway writes.

#include <cstdint>
#include <string>
#include <vector>

namespace halfway::test_support {

struct decoded_png {
    std::uint32_t width = 0;
    std::uint32_t height = 0;
    std::uint32_t channels = 0;
    std::vector<std::uint8_t> samples;    // rows top to bottom, channels interleaved
    std::vector<std::string> chunk_types; // in file order, "IHDR" first
    std::string error;                    // empty when the file is valid
};

decoded_png decode_png(const std::vector<unsigned char>& file);

} // namespace halfway::test_support
