// Issue 6: does compressing horizontal bands of one PNG in parallel, into one valid zlib
// stream, pay on this machine?
//
//   build/bench/bench_png_bands [REPEATS]        (default 15, at least 7 are useful)
//
// Renders three scenes once (S1, the default scene at 512 x 512; S2, three objects and four
// lights at 1024 x 1024; S4, the default scene's sphere at 2048 x 2048 with 256 x 128
// tessellation), then encodes each picture with:
//   - the product's encoder, renderer::encode with the "fast" preset (OpenImageIO and libpng,
//     zlib level 1, "up" row filter), the baseline;
//   - a band encoder with K = 1, 2, 4 bands: rows split into K horizontal bands, each filtered
//     with the same "up" filter (it needs only the source row above, so bands are independent)
//     and raw-deflated at level 1 on its own thread (band 0 on the calling thread), every band
//     but the last ended with Z_SYNC_FLUSH so the streams concatenate into one deflate stream,
//     behind a 2-byte zlib header and the Adler-32 of the whole filtered data (adler32_combine).
//     One IDAT chunk per band, so each thread also computes its chunk's CRC.
// Every band encoding (K = 1, 2, 3, 4, 7) is first checked: chunk CRCs, zlib inflate of the
// whole stream (which checks the Adler-32), and an OpenImageIO decode that must give the source
// pixels byte for byte; the benchmark exits 1 otherwise.
//
// Each encoder runs under three loads, since this machine has 2 cores and the daemon's workers
// may keep both busy: idle; two other threads spinning; one other thread running the product's
// encoder in a loop (another worker). Wall time medians of REPEATS, round-robin over the
// encoders so drift hits them alike; "CPU ms" sums the encoding threads' own CPU time, which is
// what a saturated machine pays per image (throughput), where wall time under load mostly shows
// the scheduler's share given to more threads. "others" is the CPU, in cores, that other
// processes used during each block (from /proc/stat): the machine is shared, and a block is only
// idle when it is near 0.

#include "standard_scenes.hpp"

#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/encoding/encode.hpp>
#include <halfway/renderer/gl/scene_renderer.hpp>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <functional>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>
#include <zlib.h>

namespace {

namespace protocol = halfway::protocol;
namespace renderer = halfway::renderer;

using clock_type = std::chrono::steady_clock;
using bytes_t = std::vector<unsigned char>;

constexpr int fast_level = 1; // renderer/src/encoding/encode.cpp, preset "fast"
constexpr unsigned char up_filter = 2;

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

double thread_cpu_ms() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

void put_u32(bytes_t& out, std::uint32_t v) {
    out.push_back(static_cast<unsigned char>(v >> 24));
    out.push_back(static_cast<unsigned char>(v >> 16));
    out.push_back(static_cast<unsigned char>(v >> 8));
    out.push_back(static_cast<unsigned char>(v));
}

std::uint32_t get_u32(const unsigned char* p) {
    return std::uint32_t{p[0]} << 24 | std::uint32_t{p[1]} << 16 | std::uint32_t{p[2]} << 8 |
           std::uint32_t{p[3]};
}

struct band_output {
    bytes_t payload;          // this band's IDAT data; band 0 starts with the zlib header
    std::size_t used = 0;     // bytes of payload filled
    uLong adler = 1;          // Adler-32 of this band's filtered bytes (1 is adler32's start)
    std::size_t filtered = 0; // filtered bytes, for adler32_combine
    uLong crc = 0;            // CRC-32 of "IDAT" + payload[0, used)
    double cpu_ms = 0;
    bool ok = false;
};

// Filters rows [begin, end) in chunks small enough to stay in cache, and deflates each chunk
// as it goes, like libpng does row by row; a band-sized filtered copy would go through memory.
void encode_band(const renderer::image& picture, std::uint32_t begin, std::uint32_t end, bool first,
                 bool last, band_output& out) {
    const double cpu_start = thread_cpu_ms();
    const std::size_t row_bytes = std::size_t{picture.width} * picture.channels;
    const std::size_t stride = row_bytes + 1;
    const std::size_t chunk_rows = std::max<std::size_t>(1, (64 * 1024) / stride);
    out.filtered = stride * (end - begin);

    z_stream zs{};
    // Raw deflate (negative window bits): no per-band header or trailer. Z_FILTERED and memory
    // level 8 are libpng's defaults for filtered rows; at level 1 the strategy changes nothing.
    if (deflateInit2(&zs, fast_level, Z_DEFLATED, -15, 8, Z_FILTERED) != Z_OK) {
        return;
    }
    out.payload.resize(deflateBound(&zs, uLong(out.filtered)) + 64);
    out.used = 0;
    if (first) {
        // CMF 0x78: deflate, 32 KiB window; FLG 0x01: "fastest" level, check bits so that
        // 0x7801 is a multiple of 31, no preset dictionary.
        out.payload[0] = 0x78;
        out.payload[1] = 0x01;
        out.used = 2;
    }
    std::vector<unsigned char> scratch(chunk_rows * stride);
    const std::vector<unsigned char> zero_row(row_bytes, 0);
    out.adler = adler32(0, nullptr, 0);
    bool ok = true;
    for (std::uint32_t row = begin; row < end && ok;) {
        const std::uint32_t chunk_end =
            static_cast<std::uint32_t>(std::min<std::size_t>(end, row + chunk_rows));
        unsigned char* dst = scratch.data();
        for (std::uint32_t y = row; y < chunk_end; ++y) {
            const unsigned char* src = picture.samples_8bit.data() + std::size_t{y} * row_bytes;
            const unsigned char* above = y == 0 ? zero_row.data() : src - row_bytes;
            *dst++ = up_filter;
            for (std::size_t i = 0; i < row_bytes; ++i) {
                dst[i] = static_cast<unsigned char>(src[i] - above[i]);
            }
            dst += row_bytes;
        }
        const std::size_t n = std::size_t(dst - scratch.data());
        out.adler = adler32(out.adler, scratch.data(), uInt(n));
        const int flush = chunk_end < end ? Z_NO_FLUSH : (last ? Z_FINISH : Z_SYNC_FLUSH);
        zs.next_in = scratch.data();
        zs.avail_in = uInt(n);
        do {
            if (out.payload.size() - out.used < 1024) {
                out.payload.resize(out.payload.size() * 2);
            }
            zs.next_out = out.payload.data() + out.used;
            zs.avail_out = uInt(out.payload.size() - out.used);
            const int ret = deflate(&zs, flush);
            out.used = std::size_t(zs.next_out - out.payload.data());
            if (ret == Z_STREAM_ERROR ||
                (flush == Z_FINISH && ret != Z_STREAM_END && zs.avail_out != 0)) {
                ok = false;
                break;
            }
        } while (zs.avail_out == 0);
        row = chunk_end;
    }
    deflateEnd(&zs);
    out.crc = crc32(crc32(0, reinterpret_cast<const Bytef*>("IDAT"), 4), out.payload.data(),
                    uInt(out.used));
    out.ok = ok;
    out.cpu_ms = thread_cpu_ms() - cpu_start;
}

struct band_result {
    bytes_t png;
    double cpu_ms = 0;
};

band_result encode_bands(const renderer::image& picture, int bands) {
    const std::uint32_t k = std::clamp<std::uint32_t>(std::uint32_t(bands), 1, picture.height);
    std::vector<band_output> outputs(k);
    const auto band_begin = [&](std::uint32_t i) {
        return std::uint32_t(std::uint64_t{picture.height} * i / k);
    };
    std::vector<std::thread> threads;
    threads.reserve(k - 1);
    for (std::uint32_t i = 1; i < k; ++i) {
        threads.emplace_back([&, i] {
            encode_band(picture, band_begin(i), band_begin(i + 1), false, i + 1 == k, outputs[i]);
        });
    }
    encode_band(picture, 0, band_begin(1), true, k == 1, outputs[0]);
    for (auto& t : threads) {
        t.join();
    }

    band_result result;
    uLong adler = outputs[0].adler;
    std::size_t total = 8 + 25 + 12 + 4; // signature, IHDR, IEND, Adler-32 trailer
    for (std::uint32_t i = 0; i < k; ++i) {
        if (!outputs[i].ok) {
            return result; // empty: the caller reports it
        }
        if (i > 0) {
            adler = adler32_combine(adler, outputs[i].adler, z_off_t(outputs[i].filtered));
        }
        total += 12 + outputs[i].used;
        result.cpu_ms += outputs[i].cpu_ms;
    }
    const double assemble_start = thread_cpu_ms();
    bytes_t& png = result.png;
    png.reserve(total);
    const unsigned char signature[] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    png.insert(png.end(), std::begin(signature), std::end(signature));
    put_u32(png, 13);
    const std::size_t ihdr_start = png.size();
    png.insert(png.end(), {'I', 'H', 'D', 'R'});
    put_u32(png, picture.width);
    put_u32(png, picture.height);
    const unsigned char colour_type[] = {0, 0, 4, 2, 6}; // by channel count: grey .. RGBA
    png.insert(png.end(), {8, colour_type[std::min(picture.channels, 4u)], 0, 0, 0});
    put_u32(png, std::uint32_t(crc32(0, png.data() + ihdr_start, uInt(png.size() - ihdr_start))));
    for (std::uint32_t i = 0; i < k; ++i) {
        band_output& band = outputs[i];
        uLong crc = band.crc;
        std::size_t length = band.used;
        unsigned char trailer[4] = {};
        if (i + 1 == k) {
            // The whole stream's Adler-32 is known only now; the CRC continues over it.
            for (int b = 0; b < 4; ++b) {
                trailer[b] = static_cast<unsigned char>(adler >> (24 - 8 * b));
            }
            crc = crc32(crc, trailer, 4);
            length += 4;
        }
        put_u32(png, std::uint32_t(length));
        png.insert(png.end(), {'I', 'D', 'A', 'T'});
        png.insert(png.end(), band.payload.begin(), band.payload.begin() + long(band.used));
        if (i + 1 == k) {
            png.insert(png.end(), std::begin(trailer), std::end(trailer));
        }
        put_u32(png, std::uint32_t(crc));
    }
    put_u32(png, 0);
    png.insert(png.end(), {'I', 'E', 'N', 'D', 0xae, 0x42, 0x60, 0x82});
    result.cpu_ms += thread_cpu_ms() - assemble_start;
    return result;
}

// Checks what a lenient decoder might not: every chunk CRC, and the zlib stream inflated
// whole (inflate verifies the Adler-32 trailer) to exactly the filtered size.
std::string check_structure(const bytes_t& png, const renderer::image& picture) {
    if (png.size() < 8 + 12) {
        return "too short";
    }
    bytes_t zdata;
    std::size_t at = 8;
    while (at + 12 <= png.size()) {
        const std::uint32_t length = get_u32(&png[at]);
        if (at + 12 + length > png.size()) {
            return "chunk runs past the end";
        }
        const uLong crc = crc32(0, &png[at + 4], uInt(length + 4));
        if (crc != get_u32(&png[at + 8 + length])) {
            return "bad chunk CRC";
        }
        if (std::memcmp(&png[at + 4], "IDAT", 4) == 0) {
            zdata.insert(zdata.end(), png.begin() + long(at + 8),
                         png.begin() + long(at + 8 + length));
        }
        at += 12 + length;
    }
    const std::size_t expected =
        std::size_t{picture.height} * (std::size_t{picture.width} * picture.channels + 1);
    bytes_t inflated(expected + 1);
    z_stream zs{};
    inflateInit(&zs);
    zs.next_in = zdata.data();
    zs.avail_in = uInt(zdata.size());
    zs.next_out = inflated.data();
    zs.avail_out = uInt(inflated.size());
    const int ret = inflate(&zs, Z_FINISH);
    const uLong out = zs.total_out;
    inflateEnd(&zs);
    if (ret != Z_STREAM_END) {
        return "zlib stream does not inflate to its end (" + std::to_string(ret) + ")";
    }
    if (out != expected) {
        return "inflated size " + std::to_string(out) + ", expected " + std::to_string(expected);
    }
    return {};
}

// OpenImageIO (libpng) decodes the bytes from memory; the pixels must equal the source's.
std::string check_decode(const bytes_t& png, const renderer::image& picture) {
    OIIO::Filesystem::IOMemReader reader(png.data(), png.size());
    auto input = OIIO::ImageInput::open("in.png", nullptr, &reader);
    if (!input) {
        return "OpenImageIO cannot open it: " + OIIO::geterror();
    }
    const OIIO::ImageSpec& spec = input->spec();
    if (spec.width != int(picture.width) || spec.height != int(picture.height) ||
        spec.nchannels != int(picture.channels)) {
        return "decoded size or channel count differs";
    }
    std::vector<std::uint8_t> pixels(picture.sample_count());
    if (!input->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, pixels.data())) {
        return "OpenImageIO cannot read it: " + input->geterror();
    }
    input->close();
    if (pixels != picture.samples_8bit) {
        return "decoded pixels differ from the source";
    }
    return {};
}

// Other work on the machine while we measure, stopped and joined on destruction.
class background_load {
public:
    enum class kind { idle, two_spinners, one_encoder };

    background_load(kind what, const renderer::image& picture) {
        const int count = what == kind::two_spinners ? 2 : what == kind::one_encoder ? 1 : 0;
        for (int i = 0; i < count; ++i) {
            threads_.emplace_back([this, what, &picture] {
                std::uint64_t x = 88172645463325252ull;
                while (!stop_.load(std::memory_order_relaxed)) {
                    if (what == kind::one_encoder) {
                        // Another worker encoding the same picture, the product's way.
                        sink_ += renderer::encode(picture, renderer::image_format::png,
                                                  protocol::compression_preset::fast)
                                     .bytes.size();
                    } else {
                        for (int j = 0; j < 100000; ++j) { // xorshift: ALU only, no memory
                            x ^= x << 13;
                            x ^= x >> 7;
                            x ^= x << 17;
                        }
                        sink_ += x;
                    }
                }
            });
        }
        // Let the load threads get going before the first measurement.
        std::this_thread::sleep_for(std::chrono::milliseconds(count > 0 ? 50 : 0));
    }
    ~background_load() {
        stop_ = true;
        for (auto& t : threads_) {
            t.join();
        }
    }
    background_load(const background_load&) = delete;
    background_load& operator=(const background_load&) = delete;

private:
    std::atomic<bool> stop_{false};
    std::atomic<std::uint64_t> sink_{0}; // keeps the work observable
    std::vector<std::thread> threads_{};
};

const char* load_name(background_load::kind what) {
    switch (what) {
    case background_load::kind::idle:
        return "idle";
    case background_load::kind::two_spinners:
        return "2 spinning threads";
    case background_load::kind::one_encoder:
        return "1 thread encoding";
    }
    return "?";
}

// CPU time in clock ticks: all CPUs' busy time (/proc/stat) and this process's (/proc/self/stat).
// Their difference over a measurement is what other processes used: this machine is shared,
// so "idle" is only idle when that is near 0.
struct cpu_ticks {
    double machine_busy = 0;
    double self = 0;
};

cpu_ticks read_cpu_ticks() {
    cpu_ticks t;
    if (FILE* f = std::fopen("/proc/stat", "r")) {
        unsigned long long v[8] = {};
        if (std::fscanf(f, "cpu %llu %llu %llu %llu %llu %llu %llu %llu", &v[0], &v[1], &v[2],
                        &v[3], &v[4], &v[5], &v[6], &v[7]) == 8) {
            t.machine_busy = double(v[0] + v[1] + v[2] + v[5] + v[6] + v[7]); // not idle, iowait
        }
        std::fclose(f);
    }
    if (FILE* f = std::fopen("/proc/self/stat", "r")) {
        char buffer[1024] = {};
        const std::size_t n = std::fread(buffer, 1, sizeof buffer - 1, f);
        buffer[n] = 0;
        // Fields 14 and 15 (utime, stime) follow the command name's closing parenthesis.
        if (const char* p = std::strrchr(buffer, ')')) {
            unsigned long long utime = 0, stime = 0;
            if (std::sscanf(p + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %llu %llu", &utime,
                            &stime) == 2) {
                t.self = double(utime + stime);
            }
        }
        std::fclose(f);
    }
    return t;
}

double others_cores(const cpu_ticks& from, const cpu_ticks& to, double seconds) {
    return (to.machine_busy - from.machine_busy - (to.self - from.self)) /
           double(sysconf(_SC_CLK_TCK)) / seconds;
}

// Waits, up to a few seconds, for a 200 ms window in which other processes use under a fifth of
// a core, so that "idle" means idle when the machine allows it; the table says what it got.
void wait_for_quiet() {
    const auto give_up = clock_type::now() + std::chrono::seconds(2);
    while (clock_type::now() < give_up) {
        const cpu_ticks before = read_cpu_ticks();
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
        if (others_cores(before, read_cpu_ticks(), 0.2) < 0.2) {
            return;
        }
    }
}

struct measured {
    double wall_ms = 0;
    double cpu_ms = 0;
    std::size_t bytes = 0;
};

} // namespace

int main(int argc, char** argv) {
    const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 15;
    renderer::scene_renderer r(renderer::gl_context::create());
    std::printf("GL: %s; %u hardware threads; medians of %d, zlib %s\n\n",
                r.info().gl_renderer.c_str(), std::thread::hardware_concurrency(), repeats,
                zlibVersion());
    struct named_scene {
        const char* name;
        std::string text;
    };
    const std::vector<named_scene> scenes{
        {"S1 512² default", std::string(protocol::default_scene_json())},
        {"S2 1024² 3 objects", halfway::bench::s2().request(0)},
        {"S4 2048² sphere 256×128", halfway::bench::s4().request(0)}};

    struct encoder {
        const char* name;
        int bands; // 0: the product's encoder
    };
    const std::vector<encoder> encoders{
        {"OIIO fast", 0}, {"bands K=1", 1}, {"bands K=2", 2}, {"bands K=4", 4}};
    const std::vector<background_load::kind> loads{background_load::kind::idle,
                                                   background_load::kind::two_spinners,
                                                   background_load::kind::one_encoder};

    std::printf("| image | load | encoder | wall ms | CPU ms | bytes | wall / OIIO | "
                "CPU / OIIO | size / OIIO |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|\n");
    std::string summary;
    for (const auto& [scene_name, text] : scenes) {
        auto parsed = protocol::parse_scene(text);
        if (!parsed.value) {
            std::fprintf(stderr, "%s: scene does not parse\n", scene_name);
            return 1;
        }
        auto rendered = r.render(*parsed.value);
        if (!rendered.picture || rendered.picture->is_float()) {
            std::fprintf(stderr, "%s: render failed: %s\n", scene_name, rendered.error.c_str());
            return 1;
        }
        const renderer::image picture = std::move(*rendered.picture);

        // Correctness first, including band counts that do not divide the height evenly.
        for (const int k : {1, 2, 3, 4, 7}) {
            const auto png = encode_bands(picture, k).png;
            std::string fault = png.empty() ? "deflate failed" : check_structure(png, picture);
            if (fault.empty()) {
                fault = check_decode(png, picture);
            }
            if (!fault.empty()) {
                std::fprintf(stderr, "%s, K=%d: %s\n", scene_name, k, fault.c_str());
                return 1;
            }
        }

        for (const auto load : loads) {
            wait_for_quiet();
            const cpu_ticks ticks_start = read_cpu_ticks();
            const auto load_start = clock_type::now();
            background_load background(load, picture);
            std::vector<std::vector<double>> wall(encoders.size());
            std::vector<std::vector<double>> cpu(encoders.size());
            std::vector<std::size_t> size(encoders.size());
            for (int rep = 0; rep < repeats + 1; ++rep) {
                for (std::size_t e = 0; e < encoders.size(); ++e) {
                    const auto start = clock_type::now();
                    double cpu_ms = 0;
                    if (encoders[e].bands == 0) {
                        const double cpu_start = thread_cpu_ms();
                        const auto out = renderer::encode(picture, renderer::image_format::png,
                                                          protocol::compression_preset::fast);
                        cpu_ms = thread_cpu_ms() - cpu_start;
                        size[e] = out.bytes.size();
                    } else {
                        const auto out = encode_bands(picture, encoders[e].bands);
                        cpu_ms = out.cpu_ms;
                        size[e] = out.png.size();
                    }
                    const double wall_ms =
                        std::chrono::duration<double, std::milli>(clock_type::now() - start)
                            .count();
                    if (rep > 0) { // the first round warms caches and allocators
                        wall[e].push_back(wall_ms);
                        cpu[e].push_back(cpu_ms);
                    }
                }
            }
            const cpu_ticks ticks_end = read_cpu_ticks();
            const double seconds =
                std::chrono::duration<double>(clock_type::now() - load_start).count();
            const double others = others_cores(ticks_start, ticks_end, seconds);
            std::vector<measured> m(encoders.size());
            for (std::size_t e = 0; e < encoders.size(); ++e) {
                m[e] = {median(wall[e]), median(cpu[e]), size[e]};
            }
            for (std::size_t e = 0; e < encoders.size(); ++e) {
                std::printf("| %s | %s (others %.2f) | %s | %.2f | %.2f | %zu | %.2f | %.2f | "
                            "%.3f |\n",
                            scene_name, load_name(load), others, encoders[e].name, m[e].wall_ms,
                            m[e].cpu_ms, m[e].bytes, m[e].wall_ms / m[0].wall_ms,
                            m[e].cpu_ms / m[0].cpu_ms, double(m[e].bytes) / double(m[0].bytes));
            }
            char line[320];
            std::snprintf(line, sizeof line,
                          "%s, %s (other processes %.2f cores): K=2 / OIIO wall %.2f, K=2 / K=1 "
                          "wall %.2f, K=2 / OIIO "
                          "CPU %.2f, K=2 / OIIO size %.3f\n",
                          scene_name, load_name(load), others, m[2].wall_ms / m[0].wall_ms,
                          m[2].wall_ms / m[1].wall_ms, m[2].cpu_ms / m[0].cpu_ms,
                          double(m[2].bytes) / double(m[0].bytes));
            summary += line;
        }
    }
    std::printf("\nall band encodings (K = 1, 2, 3, 4, 7) decoded to the source pixels\n\n%s",
                summary.c_str());
    return 0;
}
