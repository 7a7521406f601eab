#include "png_reference_decoder.hpp"

#include <cstdlib>
#include <cstring>
#include <zlib.h>

namespace halfway::test_support {

namespace {

std::uint32_t get_u32(const unsigned char* p) {
    return std::uint32_t{p[0]} << 24 | std::uint32_t{p[1]} << 16 | std::uint32_t{p[2]} << 8 |
           std::uint32_t{p[3]};
}

int paeth(int a, int b, int c) {
    const int p = a + b - c;
    const int pa = std::abs(p - a);
    const int pb = std::abs(p - b);
    const int pc = std::abs(p - c);
    if (pa <= pb && pa <= pc) {
        return a;
    }
    return pb <= pc ? b : c;
}

decoded_png failed(decoded_png out, std::string why) {
    out.error = std::move(why);
    out.samples.clear();
    return out;
}

} // namespace

decoded_png decode_png(const std::vector<unsigned char>& file) {
    decoded_png out;
    static const unsigned char signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (file.size() < 8 || std::memcmp(file.data(), signature, 8) != 0) {
        return failed(out, "no PNG signature");
    }
    std::vector<unsigned char> idat;
    bool header_seen = false;
    bool ended = false;
    for (std::size_t at = 8; at < file.size();) {
        if (ended) {
            return failed(out, "bytes after IEND");
        }
        if (file.size() - at < 12) {
            return failed(out, "truncated chunk");
        }
        const std::uint32_t length = get_u32(&file[at]);
        if (length > 0x7fffffffu || file.size() - at - 12 < length) {
            return failed(out, "chunk length past the end");
        }
        const unsigned char* type = &file[at + 4];
        const unsigned char* data = type + 4;
        if (crc32(0, type, 4 + length) != get_u32(data + length)) {
            return failed(out, "bad CRC in a chunk");
        }
        const std::string name(reinterpret_cast<const char*>(type), 4);
        out.chunk_types.push_back(name);
        if (out.chunk_types.size() == 1 && name != "IHDR") {
            return failed(out, "the first chunk is not IHDR");
        }
        if (name == "IHDR") {
            if (header_seen || length != 13) {
                return failed(out, "a second or malformed IHDR");
            }
            header_seen = true;
            out.width = get_u32(data);
            out.height = get_u32(data + 4);
            const int channels_by_type[7] = {1, 0, 3, 0, 2, 0, 4};
            if (data[8] != 8 || data[9] > 6 || channels_by_type[data[9]] == 0 || data[10] != 0 ||
                data[11] != 0 || data[12] != 0) {
                return failed(out, "not an 8-bit, non-interlaced grey/RGB/alpha image");
            }
            out.channels = std::uint32_t(channels_by_type[data[9]]);
            if (out.width == 0 || out.height == 0) {
                return failed(out, "zero width or height");
            }
        } else if (name == "IDAT") {
            if (!out.chunk_types.empty() && out.chunk_types.size() >= 2 &&
                out.chunk_types[out.chunk_types.size() - 2] != "IDAT" && !idat.empty()) {
                return failed(out, "IDAT chunks are not consecutive");
            }
            idat.insert(idat.end(), data, data + length);
        } else if (name == "IEND") {
            ended = true;
        } else if ((type[0] & 0x20) == 0) {
            return failed(out, "unknown critical chunk " + name);
        }
        at += 12 + length;
    }
    if (!ended) {
        return failed(out, "no IEND");
    }
    if (!header_seen) {
        return failed(out, "no IHDR");
    }
    const std::size_t row_bytes = std::size_t{out.width} * out.channels;
    const std::size_t expected = (row_bytes + 1) * out.height;
    // One spare byte: inflate must end exactly at `expected`, not have more to give.
    std::vector<unsigned char> raw(expected + 1);
    uLongf raw_size = static_cast<uLongf>(raw.size());
    if (uncompress(raw.data(), &raw_size, idat.data(), static_cast<uLong>(idat.size())) != Z_OK) {
        return failed(out, "zlib cannot inflate the IDAT stream (or its Adler-32 is wrong)");
    }
    if (raw_size != expected) {
        return failed(out, "the inflated data has the wrong length");
    }
    out.samples.resize(row_bytes * out.height);
    const std::size_t bpp = out.channels;
    for (std::size_t y = 0; y < out.height; ++y) {
        const unsigned char* in = &raw[y * (row_bytes + 1)];
        std::uint8_t* row = &out.samples[y * row_bytes];
        const std::uint8_t* above = y == 0 ? nullptr : row - row_bytes;
        if (in[0] > 4) {
            return failed(out, "unknown row filter type");
        }
        for (std::size_t i = 0; i < row_bytes; ++i) {
            const int a = i >= bpp ? row[i - bpp] : 0;
            const int b = above != nullptr ? above[i] : 0;
            const int c = above != nullptr && i >= bpp ? above[i - bpp] : 0;
            const int predicted[5] = {0, a, b, (a + b) / 2, paeth(a, b, c)};
            row[i] = static_cast<std::uint8_t>(in[1 + i] + predicted[in[0]]);
        }
    }
    return out;
}

} // namespace halfway::test_support
