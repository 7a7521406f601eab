// Issue 16: which PNG encoder? Every candidate against the encoder of commit 89b3fb5
// (OpenImageIO + libpng, zlib level 1, "up" filter: the `fast` preset), in one run.
//
//   build/bench/bench_png_encoders [REPEATS]               (default 15)
//   build/bench/bench_png_encoders --save-frames DIR       render once, write the frames, exit
//   build/bench/bench_png_encoders --frames DIR [REPEATS]  the frames from DIR, no GL
//   build/bench/bench_png_encoders ... --only TEXT     only the candidates whose name holds TEXT
//                                                      (repeatable; today's is always measured)
//   build/bench/bench_png_encoders ... --lossy    JPEG and WebP instead (issue 14; below)
//   build/bench/bench_png_encoders --frames DIR --callgrind
//       (under valgrind --tool=callgrind): encode each frame once with each candidate, one
//       callgrind dump per encoding, named "SCENE|CANDIDATE"
//
// The frames: S1 to S4 of bench/standard_scenes.hpp as rendered, "noise" (512² RGB, every
// sample uniform random: the worst case for deflate) and "S1 + noise" (S1 with every sample
// moved by -3..3: a dithered or grainy render, no flat regions left). Each candidate is the
// product's PNG writer (renderer/src/encoding/png_writer.hpp: its own chunks, one deflate call over
// the filtered image) with one deflate engine, level, zlib strategy and row filter.
//
// Every encoding is first checked to decode to exactly the source pixels twice: with zlib
// (chunk CRCs, inflate of the IDAT stream, which checks the Adler-32, then the filters undone
// here) and with OpenImageIO (libpng); the bench exits 1 otherwise. Then medians of REPEATS wall
// and thread CPU times, round-robin over the candidates so that the machine's drift hits them
// alike; "speed-up" is today's median CPU time over the candidate's (on this shared machine the
// wall time mostly measures the scheduler), "size" the candidate's bytes over today's.
//
// --lossy: the JPEG and WebP candidates (renderer/src/encoding/lossy_writer.hpp: libjpeg-turbo's
// TurboJPEG and libwebp's advanced API, called directly) against OpenImageIO's JPEG and WebP
// writers, at several qualities, libwebp methods and chroma subsamplings. Each encoding is
// decoded with OpenImageIO and compared with the source samples: mean and largest absolute
// error per sample (0..255); "size" is the bytes over the product's PNG `fast` preset's.

#include "encoding/lossy_writer.hpp"
#include "encoding/png_writer.hpp"
#include "standard_scenes.hpp"

#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/gl/scene_renderer.hpp>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#define HALFWAY_HAVE_CALLGRIND 1
#endif

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>
#include <zlib.h>

namespace {

namespace bench = halfway::bench;
namespace png = halfway::renderer::png;
namespace protocol = halfway::protocol;
namespace renderer = halfway::renderer;

using bytes_t = std::vector<unsigned char>;

struct frame {
    std::string name;
    std::uint32_t width = 0, height = 0, channels = 3;
    std::vector<std::uint8_t> samples;
};

double thread_cpu_ms() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

// Today's encoder, exactly as renderer::encode called it at commit 89b3fb5 for the `fast`
// preset (and `balanced`, `small` with their levels and filters).
bytes_t encode_openimageio(const frame& f, int level, int libpng_filter) {
    bytes_t bytes;
    OIIO::Filesystem::IOVecOutput memory(bytes);
    OIIO::Filesystem::IOProxy* proxy = &memory;
    auto output = OIIO::ImageOutput::create("out.png", &memory);
    OIIO::ImageSpec spec(int(f.width), int(f.height), int(f.channels), OIIO::TypeDesc::UINT8);
    if (f.channels == 4) {
        spec.alpha_channel = 3;
        spec.attribute("oiio:UnassociatedAlpha", 1);
    }
    spec.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
    spec.attribute("png:compressionLevel", level);
    spec.attribute("png:filter", libpng_filter);
    if (!output->open("out.png", spec) ||
        !output->write_image(OIIO::TypeDesc::UINT8, f.samples.data()) || !output->close()) {
        bytes.clear();
    }
    return bytes;
}

struct candidate {
    std::string name;
    std::function<bytes_t(const frame&)> encode;
};

candidate writer(std::string name, png::deflate_engine engine, int level, png::row_filter filter,
                 png::zlib_strategy strategy = png::zlib_strategy::default_strategy) {
    const png::options settings{engine, level, filter, strategy};
    return {std::move(name), [settings](const frame& f) {
                auto out = png::encode(f.samples.data(), f.width, f.height, f.channels, settings);
                if (!out.error.empty()) {
                    std::fprintf(stderr, "%s\n", out.error.c_str());
                }
                return out.bytes;
            }};
}

std::vector<candidate> candidates() {
    using png::deflate_engine;
    using png::row_filter;
    using png::zlib_strategy;
    const auto zlib = deflate_engine::zlib;
    const auto libdeflate = deflate_engine::libdeflate;
    return {
        {"today: OpenImageIO+libpng, zlib 1, up (fast)",
         [](const frame& f) {
             return encode_openimageio(f, 1, 32);
         }},
        writer("zlib 1, up", zlib, 1, row_filter::up),
        writer("zlib 1, per-row", zlib, 1, row_filter::per_row),
        writer("zlib 1 Z_RLE, up", zlib, 1, row_filter::up, zlib_strategy::rle),
        writer("zlib 1 Z_RLE, sub", zlib, 1, row_filter::sub, zlib_strategy::rle),
        writer("zlib 1 Z_RLE, per-row", zlib, 1, row_filter::per_row, zlib_strategy::rle),
        writer("zlib 1 Z_FIXED, up", zlib, 1, row_filter::up, zlib_strategy::fixed),
        writer("zlib 1 Z_FIXED, per-row", zlib, 1, row_filter::per_row, zlib_strategy::fixed),
        writer("libdeflate 1, none", libdeflate, 1, row_filter::none),
        writer("libdeflate 1, sub", libdeflate, 1, row_filter::sub),
        writer("libdeflate 1, up", libdeflate, 1, row_filter::up),
        writer("libdeflate 1, paeth", libdeflate, 1, row_filter::paeth),
        writer("libdeflate 1, per-row", libdeflate, 1, row_filter::per_row),
        writer("pixel runs, up", deflate_engine::pixel_runs, 0, row_filter::up),
        writer("pixel runs, sub", deflate_engine::pixel_runs, 0, row_filter::sub),
        writer("pixel runs, paeth", deflate_engine::pixel_runs, 0, row_filter::paeth),
        writer("pixel runs, per-row", deflate_engine::pixel_runs, 0, row_filter::per_row),
        writer("libdeflate 2, up", libdeflate, 2, row_filter::up),
        writer("libdeflate 3, up", libdeflate, 3, row_filter::up),
        writer("libdeflate 4, up", libdeflate, 4, row_filter::up),
        writer("libdeflate 6, up", libdeflate, 6, row_filter::up),
        writer("libdeflate 6, sub", libdeflate, 6, row_filter::sub),
        writer("libdeflate 9, sub", libdeflate, 9, row_filter::sub),
        writer("libdeflate 12, sub", libdeflate, 12, row_filter::sub),
        {"today balanced: OpenImageIO+libpng, zlib 6, sub",
         [](const frame& f) {
             return encode_openimageio(f, 6, 16);
         }},
        {"today small: OpenImageIO+libpng, zlib 9, sub",
         [](const frame& f) {
             return encode_openimageio(f, 9, 16);
         }},
    };
}

std::uint32_t get_u32(const unsigned char* p) {
    return std::uint32_t{p[0]} << 24 | std::uint32_t{p[1]} << 16 | std::uint32_t{p[2]} << 8 |
           std::uint32_t{p[3]};
}

// An independent decoder: the chunks walked and their CRCs checked here, the IDAT data
// inflated by zlib (which checks the Adler-32), the filters undone as the PNG specification
// writes them. An empty string when the pixels are exactly the frame's.
std::string check_with_zlib(const bytes_t& png_bytes, const frame& f) {
    static const unsigned char signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (png_bytes.size() < 8 || std::memcmp(png_bytes.data(), signature, 8) != 0) {
        return "no PNG signature";
    }
    bytes_t idat;
    bool ended = false;
    for (std::size_t at = 8; at < png_bytes.size();) {
        if (at + 12 > png_bytes.size()) {
            return "truncated chunk";
        }
        const std::uint32_t length = get_u32(&png_bytes[at]);
        if (at + 12 + length > png_bytes.size()) {
            return "chunk past the end";
        }
        const unsigned char* type = &png_bytes[at + 4];
        const uLong crc = crc32(0, type, 4 + length);
        if (crc != get_u32(type + 4 + length)) {
            return "bad CRC";
        }
        if (std::memcmp(type, "IHDR", 4) == 0 &&
            (get_u32(type + 4) != f.width || get_u32(type + 8) != f.height)) {
            return "IHDR size differs";
        }
        if (std::memcmp(type, "IDAT", 4) == 0) {
            idat.insert(idat.end(), type + 4, type + 4 + length);
        }
        ended = std::memcmp(type, "IEND", 4) == 0;
        at += 12 + length;
    }
    if (!ended) {
        return "no IEND at the end";
    }
    const std::size_t row_bytes = std::size_t{f.width} * f.channels;
    bytes_t raw((row_bytes + 1) * f.height + 1);
    uLongf raw_size = raw.size();
    if (uncompress(raw.data(), &raw_size, idat.data(), idat.size()) != Z_OK ||
        raw_size != raw.size() - 1) {
        return "zlib inflate failed or gave the wrong length";
    }
    std::vector<std::uint8_t> pixels(row_bytes * f.height);
    const std::size_t bpp = f.channels;
    for (std::size_t y = 0; y < f.height; ++y) {
        const unsigned char* in = &raw[y * (row_bytes + 1)];
        std::uint8_t* row = &pixels[y * row_bytes];
        const std::uint8_t* above = y == 0 ? nullptr : row - row_bytes;
        for (std::size_t i = 0; i < row_bytes; ++i) {
            const int a = i >= bpp ? row[i - bpp] : 0;
            const int b = above ? above[i] : 0;
            const int c = above && i >= bpp ? above[i - bpp] : 0;
            int predicted = 0;
            switch (in[0]) {
            case 0:
                break;
            case 1:
                predicted = a;
                break;
            case 2:
                predicted = b;
                break;
            case 3:
                predicted = (a + b) / 2;
                break;
            case 4: {
                const int p = a + b - c;
                const int pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
                predicted = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
                break;
            }
            default:
                return "unknown filter type";
            }
            row[i] = static_cast<std::uint8_t>(in[1 + i] + predicted);
        }
    }
    return pixels == f.samples ? std::string{} : "zlib-decoded pixels differ";
}

std::string check_with_openimageio(const bytes_t& png_bytes, const frame& f) {
    OIIO::Filesystem::IOMemReader memory(png_bytes.data(), png_bytes.size());
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    OIIO::Filesystem::IOProxy* proxy = &memory;
    config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
    auto input = OIIO::ImageInput::open("in.png", &config);
    if (!input) {
        return "OpenImageIO cannot open it: " + OIIO::geterror();
    }
    const auto& spec = input->spec();
    if (std::uint32_t(spec.width) != f.width || std::uint32_t(spec.height) != f.height ||
        std::uint32_t(spec.nchannels) != f.channels) {
        return "OpenImageIO reads another shape";
    }
    std::vector<std::uint8_t> pixels(f.samples.size());
    if (!input->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, pixels.data())) {
        return "OpenImageIO read failed: " + input->geterror();
    }
    return pixels == f.samples ? std::string{} : "OpenImageIO-decoded pixels differ";
}

// OpenImageIO's JPEG or WebP writer with its defaults but the quality ("compression" =
// "jpeg:Q" / "webp:Q"): what renderer::encode would do through OpenImageIO.
bytes_t encode_openimageio_lossy(const frame& f, const char* extension, const std::string& mode) {
    bytes_t bytes;
    OIIO::Filesystem::IOVecOutput memory(bytes);
    OIIO::Filesystem::IOProxy* proxy = &memory;
    auto output = OIIO::ImageOutput::create(extension, &memory);
    OIIO::ImageSpec spec(int(f.width), int(f.height), int(f.channels), OIIO::TypeDesc::UINT8);
    spec.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
    spec.attribute("compression", mode);
    if (!output || !output->open(extension, spec) ||
        !output->write_image(OIIO::TypeDesc::UINT8, f.samples.data()) || !output->close()) {
        bytes.clear();
    }
    return bytes;
}

struct decoded {
    std::vector<std::uint8_t> samples;
    std::uint32_t channels = 0;
    std::string error;
};

decoded decode_with_openimageio(const bytes_t& file, const char* name, const frame& f) {
    decoded out;
    OIIO::Filesystem::IOMemReader memory(file.data(), file.size());
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    OIIO::Filesystem::IOProxy* proxy = &memory;
    config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
    auto input = OIIO::ImageInput::open(name, &config);
    if (!input) {
        out.error = "OpenImageIO cannot open it: " + OIIO::geterror();
        return out;
    }
    const auto& spec = input->spec();
    if (std::uint32_t(spec.width) != f.width || std::uint32_t(spec.height) != f.height) {
        out.error = "OpenImageIO reads another size";
        return out;
    }
    out.channels = std::uint32_t(spec.nchannels);
    out.samples.resize(std::size_t{f.width} * f.height * out.channels);
    if (!input->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, out.samples.data())) {
        out.error = "OpenImageIO read failed: " + input->geterror();
    }
    return out;
}

struct lossy_candidate {
    std::string name;
    const char* decode_name; // its extension tells OpenImageIO which reader to use
    std::function<bytes_t(const frame&)> encode;
};

std::vector<lossy_candidate> lossy_candidates() {
    namespace lossy = renderer::lossy;
    std::vector<lossy_candidate> list;
    const auto jpeg = [&](std::string name, lossy::jpeg_options options) {
        list.push_back({std::move(name), "in.jpg", [options](const frame& f) {
                            auto out =
                                lossy::encode_jpeg(f.samples.data(), f.width, f.height, options);
                            return out.bytes;
                        }});
    };
    const auto webp = [&](std::string name, lossy::webp_options options) {
        list.push_back({std::move(name), "in.webp", [options](const frame& f) {
                            auto out = lossy::encode_webp(f.samples.data(), f.width, f.height,
                                                          f.channels, options);
                            return out.bytes;
                        }});
    };
    list.push_back({"PNG fast (the product's PNG default)", "in.png", [](const frame& f) {
                        return png::encode(
                                   f.samples.data(), f.width, f.height, f.channels,
                                   {png::deflate_engine::pixel_runs, 0, png::row_filter::up})
                            .bytes;
                    }});
    list.push_back({"OpenImageIO JPEG 90", "in.jpg", [](const frame& f) {
                        return encode_openimageio_lossy(f, "out.jpg", "jpeg:90");
                    }});
    const auto half = lossy::chroma_subsampling::half;
    const auto full = lossy::chroma_subsampling::full;
    for (int q : {75, 85, 90, 95}) {
        jpeg("TurboJPEG " + std::to_string(q) + " 4:2:0", {q, half, false});
    }
    jpeg("TurboJPEG 90 4:2:0 fast DCT", {90, half, true});
    jpeg("TurboJPEG 75 4:4:4", {75, full, false});
    jpeg("TurboJPEG 90 4:4:4 (the default)", {90, full, false});
    jpeg("TurboJPEG 95 4:4:4", {95, full, false});
    list.push_back({"OpenImageIO WebP 80", "in.webp", [](const frame& f) {
                        return encode_openimageio_lossy(f, "out.webp", "webp:80");
                    }});
    for (int method : {0, 2, 4}) {
        for (int q : {75, 80, 90}) {
            webp("libwebp " + std::to_string(q) + " method " + std::to_string(method) +
                     (q == 80 && method == 0 ? " (the default)" : ""),
                 {q, method, false});
        }
    }
    webp("libwebp lossless, effort 0 method 0", {0, 0, true});
    webp("libwebp lossless, effort 25 method 1", {25, 1, true});
    return list;
}

int run_lossy(const std::vector<frame>& frames, int repeats) {
    const auto candidates = lossy_candidates();
    const png::options png_fast{png::deflate_engine::pixel_runs, 0, png::row_filter::up};
    int failures = 0;
    for (const auto& f : frames) {
        const auto png_bytes =
            png::encode(f.samples.data(), f.width, f.height, f.channels, png_fast).bytes.size();
        struct row {
            std::size_t bytes = 0;
            double mean_error = 0;
            int max_error = 0;
        };
        std::vector<row> rows;
        for (const auto& c : candidates) {
            const auto bytes = c.encode(f);
            const auto back = decode_with_openimageio(bytes, c.decode_name, f);
            if (bytes.empty() || !back.error.empty()) {
                std::fprintf(stderr, "%s, %s: %s\n", f.name.c_str(), c.name.c_str(),
                             bytes.empty() ? "no bytes" : back.error.c_str());
                ++failures;
                rows.push_back({});
                continue;
            }
            // Compared on the channels both have (a JPEG has no alpha).
            const std::size_t shared = std::min(back.channels, f.channels);
            const std::size_t pixels = std::size_t{f.width} * f.height;
            double sum = 0;
            int largest = 0;
            for (std::size_t i = 0; i < pixels; ++i) {
                for (std::size_t k = 0; k < shared; ++k) {
                    const int d = std::abs(int(back.samples[i * back.channels + k]) -
                                           int(f.samples[i * f.channels + k]));
                    sum += d;
                    largest = std::max(largest, d);
                }
            }
            rows.push_back({bytes.size(), sum / double(pixels * shared), largest});
        }
        std::vector<std::vector<double>> cpu(candidates.size());
        for (int r = 0; r < repeats; ++r) {
            for (std::size_t i = 0; i < candidates.size(); ++i) {
                const double cpu_start = thread_cpu_ms();
                const auto bytes = candidates[i].encode(f);
                cpu[i].push_back(thread_cpu_ms() - cpu_start);
            }
        }
        std::printf("## %s: %u x %u x %u; PNG fast %zu bytes; medians of %d\n\n", f.name.c_str(),
                    f.width, f.height, f.channels, png_bytes, repeats);
        std::printf("| encoder | CPU ms | KB | size / PNG fast | mean abs error | max error |\n"
                    "|---|---|---|---|---|---|\n");
        for (std::size_t i = 0; i < candidates.size(); ++i) {
            std::printf("| %s | %.2f | %.1f | %.3f | %.3f | %d |\n", candidates[i].name.c_str(),
                        median(cpu[i]), double(rows[i].bytes) / 1024.0,
                        double(rows[i].bytes) / double(png_bytes), rows[i].mean_error,
                        rows[i].max_error);
        }
        std::printf("\n");
        std::fflush(stdout);
    }
    return failures == 0 ? 0 : 1;
}

std::vector<frame> render_frames() {
    renderer::scene_renderer r(renderer::gl_context::create());
    std::vector<frame> frames;
    for (const char* name : {"s1", "s2", "s3", "s4"}) {
        const auto scene = protocol::parse_scene(bench::standard_scene(name).request(0));
        auto rendered = r.render(*scene.value);
        if (!rendered.picture) {
            std::fprintf(stderr, "render of %s failed: %s\n", name, rendered.error.c_str());
            std::exit(1);
        }
        const auto& picture = *rendered.picture;
        frames.push_back({std::string(1, char(std::toupper(name[0]))) + (name + 1), picture.width,
                          picture.height, picture.channels, picture.samples_8bit});
    }
    std::mt19937 random(16);
    frame noise{"noise 512²", 512, 512, 3, std::vector<std::uint8_t>(512 * 512 * 3)};
    for (auto& s : noise.samples) {
        s = static_cast<std::uint8_t>(random() & 0xff);
    }
    frame grainy = frames.front();
    grainy.name = "S1 + noise";
    for (auto& s : grainy.samples) {
        s = static_cast<std::uint8_t>(std::clamp(int(s) + int(random() % 7) - 3, 0, 255));
    }
    frames.push_back(std::move(noise));
    frames.push_back(std::move(grainy));
    return frames;
}

// DIR/NAME.raw: "WIDTH HEIGHT CHANNELS\n" then the samples.
void save_frames(const std::vector<frame>& frames, const std::string& dir) {
    std::ofstream index(dir + "/index.txt");
    for (std::size_t i = 0; i < frames.size(); ++i) {
        const auto& f = frames[i];
        index << f.name << '\n';
        std::ofstream out(dir + "/" + std::to_string(i) + ".raw", std::ios::binary);
        out << f.width << ' ' << f.height << ' ' << f.channels << '\n';
        out.write(reinterpret_cast<const char*>(f.samples.data()),
                  std::streamsize(f.samples.size()));
    }
}

std::vector<frame> load_frames(const std::string& dir) {
    std::ifstream index(dir + "/index.txt");
    std::vector<frame> frames;
    for (std::string name; std::getline(index, name);) {
        std::ifstream in(dir + "/" + std::to_string(frames.size()) + ".raw", std::ios::binary);
        frame f;
        f.name = name;
        in >> f.width >> f.height >> f.channels;
        in.get();
        f.samples.resize(std::size_t{f.width} * f.height * f.channels);
        in.read(reinterpret_cast<char*>(f.samples.data()), std::streamsize(f.samples.size()));
        if (!in) {
            std::fprintf(stderr, "cannot read frame %zu of %s\n", frames.size(), dir.c_str());
            std::exit(1);
        }
        frames.push_back(std::move(f));
    }
    return frames;
}

} // namespace

int main(int argc, char** argv) {
    std::vector<std::string> args(argv + 1, argv + argc);
    std::string frames_dir, save_dir;
    bool callgrind = false;
    bool lossy = false;
    std::vector<std::string> only;
    int repeats = 15;
    for (std::size_t i = 0; i < args.size(); ++i) {
        if (args[i] == "--frames" && i + 1 < args.size()) {
            frames_dir = args[++i];
        } else if (args[i] == "--save-frames" && i + 1 < args.size()) {
            save_dir = args[++i];
        } else if (args[i] == "--only" && i + 1 < args.size()) {
            only.push_back(args[++i]);
        } else if (args[i] == "--lossy") {
            lossy = true;
        } else if (args[i] == "--callgrind") {
            callgrind = true;
        } else {
            repeats = std::max(1, std::atoi(args[i].c_str()));
        }
    }
    const std::vector<frame> frames =
        frames_dir.empty() ? render_frames() : load_frames(frames_dir);
    if (!save_dir.empty()) {
        save_frames(frames, save_dir);
        return 0;
    }
    if (lossy) {
        return run_lossy(frames, repeats);
    }
    auto encoders = candidates();
    if (!only.empty()) {
        // Today's encoder stays first: every ratio is against it.
        encoders.erase(std::remove_if(encoders.begin() + 1, encoders.end(),
                                      [&](const candidate& c) {
                                          return std::none_of(
                                              only.begin(), only.end(), [&](const std::string& t) {
                                                  return c.name.find(t) != std::string::npos;
                                              });
                                      }),
                       encoders.end());
    }
    if (callgrind) {
#ifdef HALFWAY_HAVE_CALLGRIND
        for (const auto& f : frames) {
            for (const auto& c : encoders) {
                c.encode(f); // warm: allocations and per-thread compressors exist, as in a worker
                const std::string label = f.name + "|" + c.name;
                CALLGRIND_ZERO_STATS;
                const auto bytes = c.encode(f);
                CALLGRIND_DUMP_STATS_AT(label.c_str());
                if (bytes.empty()) {
                    return 1;
                }
            }
        }
        return 0;
#else
        std::fprintf(stderr, "built without valgrind/callgrind.h\n");
        return 2;
#endif
    }

    int failures = 0;
    for (const auto& f : frames) {
        std::vector<std::size_t> sizes;
        for (const auto& c : encoders) {
            const auto bytes = c.encode(f);
            for (const std::string& problem :
                 {check_with_zlib(bytes, f), check_with_openimageio(bytes, f)}) {
                if (!problem.empty()) {
                    std::fprintf(stderr, "%s, %s: %s\n", f.name.c_str(), c.name.c_str(),
                                 problem.c_str());
                    ++failures;
                }
            }
            sizes.push_back(bytes.size());
        }
        std::vector<std::vector<double>> wall(encoders.size()), cpu(encoders.size());
        for (int r = 0; r < repeats; ++r) {
            for (std::size_t i = 0; i < encoders.size(); ++i) {
                const double cpu_start = thread_cpu_ms();
                const auto start = std::chrono::steady_clock::now();
                const auto bytes = encoders[i].encode(f);
                wall[i].push_back(std::chrono::duration<double, std::milli>(
                                      std::chrono::steady_clock::now() - start)
                                      .count());
                cpu[i].push_back(thread_cpu_ms() - cpu_start);
            }
        }
        const double today_cpu = median(cpu[0]);
        std::printf("## %s: %u x %u x %u, raw %zu bytes; medians of %d\n\n", f.name.c_str(),
                    f.width, f.height, f.channels, f.samples.size(), repeats);
        std::printf("| encoder | CPU ms | wall ms | speed-up | bytes | size |\n"
                    "|---|---|---|---|---|---|\n");
        for (std::size_t i = 0; i < encoders.size(); ++i) {
            const double ms = median(cpu[i]);
            std::printf("| %s | %.3f | %.3f | %.2f | %zu | %.3f |\n", encoders[i].name.c_str(), ms,
                        median(wall[i]), today_cpu / ms, sizes[i],
                        double(sizes[i]) / double(sizes[0]));
        }
        std::printf("\n");
        std::fflush(stdout);
    }
    if (failures != 0) {
        std::fprintf(stderr, "%d encodings did not decode to the source pixels\n", failures);
        return 1;
    }
    std::printf("every encoding decoded (zlib and OpenImageIO) to exactly the source pixels\n");
    return 0;
}
