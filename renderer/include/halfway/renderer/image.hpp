#pragma once

#include <cstdint>
#include <vector>

namespace halfway::renderer {

// A rendered picture in memory: rows top to bottom, channels interleaved, straight (not
// premultiplied) alpha. 3 channels (RGB) when the scene is opaque, 4 (RGBA) otherwise. Exactly
// one of the two sample vectors is filled: 8-bit samples for PNG and other 8-bit formats, with
// each value round(clamp(c, 0, 1) * 255) (docs/protocol.md section 8); floats for EXR and for
// tests, unclamped when the scene was rendered for float output.
struct image {
    std::uint32_t width = 0;
    std::uint32_t height = 0;
    std::uint32_t channels = 3;
    std::vector<std::uint8_t> samples_8bit;
    std::vector<float> samples_float;

    bool is_float() const { return !samples_float.empty(); }
    std::size_t sample_count() const { return std::size_t{width} * height * channels; }
};

} // namespace halfway::renderer
