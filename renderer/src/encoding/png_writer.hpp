#pragma once

// The PNG writer behind renderer::encode: row filtering, one deflate call over the whole filtered
// image, and the chunks written here (signature, IHDR, oFFs, IDAT, IEND), so that the deflate
// engine, its level and the row filter can be chosen by measurement (bench/png_encoders.cpp,
// docs/performance.md "PNG encoder"). Private to the renderer; the bench and the unit tests
// reach it through renderer/src.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace halfway::renderer::png {

// The PNG row filter types (PNG specification section 9.2), plus the per-row choice.
enum class row_filter : std::uint8_t {
    none = 0,
    sub = 1,
    up = 2,
    average = 3,
    paeth = 4,
    // Each row gets the filter whose output has the least sum of absolute values (as signed
    // bytes), the heuristic of the PNG specification (section 12.8) and of libpng; ties go to the
    // lower filter type, so the choice is deterministic.
    per_row = 5,
};

enum class deflate_engine : std::uint8_t {
    zlib,       // zlib's deflate, level 1..9 with a zlib strategy
    libdeflate, // libdeflate's whole-buffer compressor, level 1..12
    pixel_runs, // this project's encoder for rendered frames (pixel_run_deflate.hpp); no levels
};

// zlib's strategies (zlib.h Z_DEFAULT_STRATEGY, Z_FILTERED, Z_HUFFMAN_ONLY, Z_RLE, Z_FIXED),
// repeated so that this header needs no zlib.h; unused by libdeflate.
enum class zlib_strategy : std::uint8_t {
    default_strategy = 0,
    filtered = 1,
    huffman_only = 2,
    rle = 3,
    fixed = 4,
};

struct options {
    deflate_engine engine = deflate_engine::libdeflate;
    int level = 1;
    row_filter filter = row_filter::up;
    zlib_strategy strategy = zlib_strategy::default_strategy;
};

struct result {
    std::vector<unsigned char> bytes;
    std::string error; // empty on success
};

// An 8-bit image, rows top to bottom, `channels` interleaved samples per pixel: 1 grey, 2 grey
// and alpha, 3 RGB, 4 RGBA (straight alpha). The same pixels and options give the same bytes.
result encode(const std::uint8_t* samples, std::uint32_t width, std::uint32_t height,
              std::uint32_t channels, const options& settings);

// The filtered scanlines, each row's filter type byte first: what is deflated. For tests.
std::vector<std::uint8_t> filter_rows(const std::uint8_t* samples, std::uint32_t width,
                                      std::uint32_t height, std::uint32_t channels,
                                      row_filter filter);

} // namespace halfway::renderer::png
