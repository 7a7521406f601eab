#pragma once

#include <cstdint>
#include <vector>

namespace halfway::renderer {

// A rendered picture in memory: rows top to bottom, channels interleaved. 3 channels (RGB) when
// the scene is opaque, 4 (RGBA) otherwise. Exactly one of the two sample vectors is filled:
// 8-bit samples for PNG and other 8-bit formats, with each value round(clamp(c, 0, 1) * 255)
// (docs/protocol.md section 8), in straight alpha (the background's own colour where nothing
// covers a pixel); floats for EXR and for tests, unclamped when the scene was rendered for float
// output, in premultiplied (associated) alpha as OpenEXR expects.
struct image {
    std::uint32_t width = 0;
    std::uint32_t height = 0;
    std::uint32_t channels = 3;
    std::vector<std::uint8_t> samples_8bit;
    std::vector<float> samples_float;
    // Colour multiplied by alpha (only ever with 4 channels): the renderer's float samples.
    bool premultiplied_alpha = false;

    bool is_float() const { return !samples_float.empty(); }
    std::size_t sample_count() const { return std::size_t{width} * height * channels; }
};

} // namespace halfway::renderer
