#pragma once

// The JPEG and WebP encoders behind renderer::encode: libjpeg-turbo's TurboJPEG API and
// libwebp's advanced API, called directly rather than through OpenImageIO, whose WebP writer
// always asks for libwebp's slowest method (bench/png_encoders.cpp --lossy;
// docs/performance.md, "JPEG and WebP"). Pure CPU work, safe on any thread; the same samples and
// options give the same bytes.

#include <cstdint>
#include <string>
#include <vector>

namespace halfway::renderer::lossy {

struct encoded {
    std::vector<unsigned char> bytes;
    std::string error; // empty on success
};

enum class chroma_subsampling {
    half, // 4:2:0, one chroma sample per 2x2 pixels
    full, // 4:4:4, chroma at every pixel
};

struct jpeg_options {
    int quality = 90; // 1..100 (libjpeg's scale)
    chroma_subsampling subsampling = chroma_subsampling::half;
    bool fast_dct = false; // libjpeg-turbo's less exact integer DCT
};

struct webp_options {
    int quality = 80; // 1..100 (libwebp's scale; for lossless, the effort)
    int method = 0;   // libwebp's speed/size trade-off: 0 fastest .. 6 smallest
    bool lossless = false;
};

// `samples`: width x height RGB triples, rows top to bottom.
encoded encode_jpeg(const std::uint8_t* samples, std::uint32_t width, std::uint32_t height,
                    const jpeg_options& options);

// `samples`: width x height pixels of `channels` (3: RGB, 4: RGBA in straight alpha) samples.
// The RGB under fully transparent pixels is kept (libwebp's `exact`), as PNG keeps it.
encoded encode_webp(const std::uint8_t* samples, std::uint32_t width, std::uint32_t height,
                    std::uint32_t channels, const webp_options& options);

} // namespace halfway::renderer::lossy
