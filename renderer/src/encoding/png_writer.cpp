#include "encoding/png_writer.hpp"

#include "encoding/pixel_run_deflate.hpp"

#include <algorithm>
#include <array>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <libdeflate.h>
#include <memory>
#include <string_view>
#include <zlib.h>

namespace halfway::renderer::png {

namespace {

// PNG limits a chunk to 2^31 - 1 bytes; a smaller bound keeps the largest chunk a decoder must
// take in one piece modest. Images up to 1 GiB compressed are one IDAT.
constexpr std::size_t max_idat_bytes = std::size_t{1} << 30;

void put_u32(unsigned char* out, std::uint32_t v) {
    out[0] = static_cast<unsigned char>(v >> 24);
    out[1] = static_cast<unsigned char>(v >> 16);
    out[2] = static_cast<unsigned char>(v >> 8);
    out[3] = static_cast<unsigned char>(v);
}

// Appends one chunk: length, type, data, CRC-32 of type and data.
void put_chunk(std::vector<unsigned char>& out, std::string_view type, const unsigned char* data,
               std::size_t size) {
    const std::size_t at = out.size();
    out.resize(at + 12 + size);
    unsigned char* chunk = out.data() + at;
    put_u32(chunk, static_cast<std::uint32_t>(size));
    std::memcpy(chunk + 4, type.data(), 4);
    if (size != 0) {
        std::memcpy(chunk + 8, data, size);
    }
    const std::uint32_t crc = libdeflate_crc32(0, chunk + 4, 4 + size);
    put_u32(chunk + 8 + size, crc);
}

// Each filter reads only the raw samples (this row and the one above), never its own output, so
// 16 bytes go at once (GCC/Clang vector extensions: SSE2 on x86-64, which every x86-64 has). GCC
// 12 at -O2 leaves such loops scalar, as it cannot rule out that `out` aliases the rows.
using bytes16 = std::uint8_t __attribute__((vector_size(16)));

bytes16 load16(const std::uint8_t* p) {
    bytes16 v;
    std::memcpy(&v, p, 16);
    return v;
}

void store16(std::uint8_t* p, bytes16 v) {
    std::memcpy(p, &v, 16);
}

void filter_none(const std::uint8_t* row, std::size_t n, std::uint8_t* out) {
    std::memcpy(out, row, n);
}

void filter_sub(const std::uint8_t* row, std::size_t n, std::size_t bpp, std::uint8_t* out) {
    const std::size_t head = std::min(bpp, n);
    std::memcpy(out, row, head);
    std::size_t i = head;
    for (; i + 16 <= n; i += 16) {
        store16(out + i, load16(row + i) - load16(row + i - bpp));
    }
    for (; i < n; ++i) {
        out[i] = static_cast<std::uint8_t>(row[i] - row[i - bpp]);
    }
}

void filter_up(const std::uint8_t* row, const std::uint8_t* above, std::size_t n,
               std::uint8_t* out) {
    std::size_t i = 0;
    for (; i + 16 <= n; i += 16) {
        store16(out + i, load16(row + i) - load16(above + i));
    }
    for (; i < n; ++i) {
        out[i] = static_cast<std::uint8_t>(row[i] - above[i]);
    }
}

void filter_average(const std::uint8_t* row, const std::uint8_t* above, std::size_t n,
                    std::size_t bpp, std::uint8_t* out) {
    const std::size_t head = std::min(bpp, n);
    for (std::size_t i = 0; i < head; ++i) {
        out[i] = static_cast<std::uint8_t>(row[i] - (above[i] >> 1));
    }
    std::size_t i = head;
    for (; i + 16 <= n; i += 16) {
        const bytes16 a = load16(row + i - bpp);
        const bytes16 b = load16(above + i);
        // floor((a + b) / 2) without leaving 8 bits
        store16(out + i, load16(row + i) - ((a & b) + ((a ^ b) >> 1)));
    }
    for (; i < n; ++i) {
        out[i] = static_cast<std::uint8_t>(row[i] - ((unsigned{row[i - bpp]} + above[i]) >> 1));
    }
}

std::uint8_t paeth_predictor(int a, int b, int c) {
    const int p = a + b - c;
    const int pa = std::abs(p - a);
    const int pb = std::abs(p - b);
    const int pc = std::abs(p - c);
    if (pa <= pb && pa <= pc) {
        return static_cast<std::uint8_t>(a);
    }
    return static_cast<std::uint8_t>(pb <= pc ? b : c);
}

void filter_paeth(const std::uint8_t* row, const std::uint8_t* above, std::size_t n,
                  std::size_t bpp, std::uint8_t* out) {
    const std::size_t head = std::min(bpp, n);
    for (std::size_t i = 0; i < head; ++i) {
        out[i] = static_cast<std::uint8_t>(row[i] - above[i]); // predictor(0, b, 0) is b
    }
    for (std::size_t i = bpp; i < n; ++i) {
        out[i] = static_cast<std::uint8_t>(row[i] -
                                           paeth_predictor(row[i - bpp], above[i], above[i - bpp]));
    }
}

void filter_row(row_filter filter, const std::uint8_t* row, const std::uint8_t* above,
                std::size_t n, std::size_t bpp, std::uint8_t* out) {
    switch (filter) {
    case row_filter::none:
        filter_none(row, n, out);
        return;
    case row_filter::sub:
        filter_sub(row, n, bpp, out);
        return;
    case row_filter::up:
        filter_up(row, above, n, out);
        return;
    case row_filter::average:
        filter_average(row, above, n, bpp, out);
        return;
    case row_filter::paeth:
    case row_filter::per_row:
        filter_paeth(row, above, n, bpp, out);
        return;
    }
}

std::uint64_t sum_of_absolute_values(const std::uint8_t* data, std::size_t n) {
    std::uint64_t sum = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const unsigned v = data[i];
        sum += v < 128 ? v : 256 - v;
    }
    return sum;
}

struct compressor_deleter {
    void operator()(libdeflate_compressor* c) const { libdeflate_free_compressor(c); }
};

// A compressor holds its match-finder tables (hundreds of KiB at high levels): one per level and
// thread, kept, rather than allocated and cleared for every image.
libdeflate_compressor* libdeflate_for_level(int level) {
    thread_local std::array<std::unique_ptr<libdeflate_compressor, compressor_deleter>, 13> cache;
    auto& slot = cache[static_cast<std::size_t>(level)];
    if (!slot) {
        slot.reset(libdeflate_alloc_compressor(level));
    }
    return slot.get();
}

// Scratch memory kept by each thread between images: the filtered rows and the deflate output
// of a 2048² RGBA frame are 16 MiB each, and fresh memory would cost a page fault per 4 KiB and
// zeroing on every frame. A buffer larger than keep_bytes is freed after its image, so a rare
// huge image does not pin its memory in every worker.
class scratch_buffer {
public:
    static constexpr std::size_t keep_bytes = std::size_t{24} << 20;

    std::uint8_t* get(std::size_t size) {
        if (size > capacity_) {
            data_.reset(new std::uint8_t[size]); // no value-initialisation: every byte is written
            capacity_ = size;
        }
        return data_.get();
    }
    void release_if_large() {
        if (capacity_ > keep_bytes) {
            data_.reset();
            capacity_ = 0;
        }
    }

private:
    std::unique_ptr<std::uint8_t[]> data_;
    std::size_t capacity_ = 0;
};

// Filters rows [first_row, end_row) of the image into `filtered` (each row at its place).
void filter_row_range(const std::uint8_t* samples, std::uint32_t width, std::uint32_t channels,
                      row_filter filter, std::size_t first_row, std::size_t end_row,
                      std::uint8_t* filtered) {
    const std::size_t bpp = channels;
    const std::size_t row_bytes = std::size_t{width} * channels;
    thread_local std::vector<std::uint8_t> zero_row;
    if (first_row == 0) {
        zero_row.assign(row_bytes, 0);
    }
    thread_local std::vector<std::uint8_t> trial;
    if (filter == row_filter::per_row) {
        trial.resize(5 * row_bytes);
    }
    for (std::size_t y = first_row; y < end_row; ++y) {
        const std::uint8_t* row = samples + y * row_bytes;
        const std::uint8_t* above = y == 0 ? zero_row.data() : row - row_bytes;
        std::uint8_t* out = filtered + y * (row_bytes + 1);
        if (filter != row_filter::per_row) {
            out[0] = static_cast<std::uint8_t>(filter);
            filter_row(filter, row, above, row_bytes, bpp, out + 1);
            continue;
        }
        std::size_t best = 0;
        std::uint64_t best_sum = UINT64_MAX;
        for (std::size_t type = 0; type < 5; ++type) {
            std::uint8_t* candidate = trial.data() + type * row_bytes;
            filter_row(static_cast<row_filter>(type), row, above, row_bytes, bpp, candidate);
            const std::uint64_t sum = sum_of_absolute_values(candidate, row_bytes);
            if (sum < best_sum) {
                best_sum = sum;
                best = type;
            }
        }
        out[0] = static_cast<std::uint8_t>(best);
        std::memcpy(out + 1, trial.data() + best * row_bytes, row_bytes);
    }
}

void filter_rows_into(const std::uint8_t* samples, std::uint32_t width, std::uint32_t height,
                      std::uint32_t channels, row_filter filter, std::uint8_t* filtered) {
    filter_row_range(samples, width, channels, filter, 0, height, filtered);
}

// The filtered image, made row by row as the frame encoder reaches it.
class rows_on_demand final : public filtered_source {
public:
    rows_on_demand(const std::uint8_t* samples, std::uint32_t width, std::uint32_t height,
                   std::uint32_t channels, row_filter filter, std::uint8_t* filtered)
        : samples_(samples), width_(width), height_(height), channels_(channels), filter_(filter),
          filtered_(filtered), stride_(std::size_t{width} * channels + 1) {}

    std::size_t make_ready(std::size_t at_least) override {
        const std::size_t rows = std::min<std::size_t>(height_, (at_least + stride_ - 1) / stride_);
        if (rows > done_) {
            filter_row_range(samples_, width_, channels_, filter_, done_, rows, filtered_);
            done_ = rows;
        }
        return done_ * stride_;
    }

private:
    const std::uint8_t* samples_;
    std::uint32_t width_, height_, channels_;
    row_filter filter_;
    std::uint8_t* filtered_;
    std::size_t stride_;
    std::size_t done_ = 0;
};

struct zlib_stream {
    const std::uint8_t* data = nullptr;
    std::size_t size = 0;
};

// Deflates `filtered` into a zlib stream in `out`; the error is empty on success.
std::string deflate_zlib_stream(const std::uint8_t* filtered, std::size_t filtered_size,
                                std::size_t pixel_bytes, std::size_t row_bytes,
                                filtered_source* source, const options& settings,
                                scratch_buffer& out, zlib_stream& stream) {
    if (settings.engine == deflate_engine::pixel_runs) {
        // Its output grows as it goes (a compressed frame is small): kept like the others.
        thread_local std::vector<std::uint8_t> runs;
        pixel_run_deflate(filtered, filtered_size, pixel_bytes, row_bytes, source, runs);
        stream.data = runs.data();
        stream.size = runs.size();
        if (runs.capacity() > scratch_buffer::keep_bytes) {
            // Copied out, so that a huge noisy image does not pin its memory in the thread.
            std::uint8_t* copy = out.get(runs.size());
            std::memcpy(copy, runs.data(), runs.size());
            stream.data = copy;
            std::vector<std::uint8_t>().swap(runs);
        }
        return {};
    }
    if (settings.engine == deflate_engine::libdeflate) {
        if (settings.level < 1 || settings.level > 12) {
            return "libdeflate level " + std::to_string(settings.level) + " is not 1..12";
        }
        libdeflate_compressor* compressor = libdeflate_for_level(settings.level);
        if (compressor == nullptr) {
            return "libdeflate could not allocate a compressor";
        }
        const std::size_t bound = libdeflate_zlib_compress_bound(compressor, filtered_size);
        std::uint8_t* output = out.get(bound);
        stream.data = output;
        stream.size = libdeflate_zlib_compress(compressor, filtered, filtered_size, output, bound);
        if (stream.size == 0) {
            return "libdeflate: output exceeded its own bound";
        }
        return {};
    }
    if (settings.level < 0 || settings.level > 9) {
        return "zlib level " + std::to_string(settings.level) + " is not 0..9";
    }
    if (filtered_size > UINT_MAX) {
        return "zlib takes at most 4 GiB in one call";
    }
    z_stream z{};
    if (deflateInit2(&z, settings.level, Z_DEFLATED, 15, 8, static_cast<int>(settings.strategy)) !=
        Z_OK) {
        return "zlib deflateInit2 failed";
    }
    const std::size_t bound = deflateBound(&z, static_cast<uLong>(filtered_size));
    z.next_in = const_cast<Bytef*>(filtered);
    z.avail_in = static_cast<uInt>(filtered_size);
    z.next_out = out.get(bound);
    z.avail_out = static_cast<uInt>(std::min<std::size_t>(bound, UINT_MAX));
    const int status = deflate(&z, Z_FINISH);
    stream.data = out.get(bound);
    stream.size = z.total_out;
    deflateEnd(&z);
    return status == Z_STREAM_END ? std::string{} : "zlib deflate did not finish";
}

} // namespace

std::vector<std::uint8_t> filter_rows(const std::uint8_t* samples, std::uint32_t width,
                                      std::uint32_t height, std::uint32_t channels,
                                      row_filter filter) {
    std::vector<std::uint8_t> filtered((std::size_t{width} * channels + 1) * height);
    filter_rows_into(samples, width, height, channels, filter, filtered.data());
    return filtered;
}

result encode(const std::uint8_t* samples, std::uint32_t width, std::uint32_t height,
              std::uint32_t channels, const options& settings) {
    result out;
    static constexpr std::array<std::uint8_t, 5> colour_types{0, 0, 4, 2, 6};
    if (channels < 1 || channels > 4) {
        out.error = "PNG takes 1 to 4 channels, not " + std::to_string(channels);
        return out;
    }
    if (width == 0 || height == 0 || width > 0x7fffffffu || height > 0x7fffffffu) {
        out.error = "PNG dimensions must be 1 to 2^31 - 1";
        return out;
    }
    thread_local scratch_buffer filtered_buffer;
    thread_local scratch_buffer stream_buffer;
    const std::size_t filtered_size = (std::size_t{width} * channels + 1) * height;
    std::uint8_t* filtered = filtered_buffer.get(filtered_size);
    // The frame encoder filters as it goes; the libraries take the whole filtered image.
    rows_on_demand rows(samples, width, height, channels, settings.filter, filtered);
    if (settings.engine != deflate_engine::pixel_runs) {
        rows.make_ready(filtered_size);
    }
    zlib_stream stream;
    out.error =
        deflate_zlib_stream(filtered, filtered_size, channels, std::size_t{width} * channels + 1,
                            &rows, settings, stream_buffer, stream);
    filtered_buffer.release_if_large();
    if (!out.error.empty()) {
        stream_buffer.release_if_large();
        return out;
    }
    const std::size_t idat_count = (stream.size + max_idat_bytes - 1) / max_idat_bytes;
    out.bytes.reserve(8 + 25 + 21 + 12 * idat_count + stream.size + 12);
    static constexpr std::array<unsigned char, 8> signature{0x89, 'P',  'N',  'G',
                                                            '\r', '\n', 0x1a, '\n'};
    out.bytes.assign(signature.begin(), signature.end());
    std::array<unsigned char, 13> header{};
    put_u32(header.data(), width);
    put_u32(header.data() + 4, height);
    header[8] = 8; // bits per sample
    header[9] = colour_types[channels];
    // compression 0 (deflate), filter method 0 (adaptive, five types), interlace 0 (none)
    put_chunk(out.bytes, "IHDR", header.data(), header.size());
    // An image offset of (0, 0) pixels, as OpenImageIO's PNG writer writes it, so that a PNG of
    // this writer and one of OpenImageIO carry the same metadata.
    const std::array<unsigned char, 9> offset{};
    put_chunk(out.bytes, "oFFs", offset.data(), offset.size());
    for (std::size_t at = 0; at < stream.size; at += max_idat_bytes) {
        put_chunk(out.bytes, "IDAT", stream.data + at, std::min(max_idat_bytes, stream.size - at));
    }
    put_chunk(out.bytes, "IEND", nullptr, 0);
    stream_buffer.release_if_large();
    return out;
}

} // namespace halfway::renderer::png
