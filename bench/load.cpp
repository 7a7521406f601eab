// The end-to-end load generator of issue 6: POST /v1/render to a running halfwayd over loopback
// with keep-alive, every request a different scene (bench/standard_scenes.hpp), in one of two
// modes:
//
//   bench_load --port P --scene s1 --closed C [--seconds T] [--warmup W]
//       closed loop: C connections, each sends its next request when the last answer arrived.
//       Throughput is the number of answers per second; latency is from send to last byte.
//
//   bench_load --scene s3 --print N
//       writes the text of request N (the scene with its light moved by 1e-9 N) to stdout.
//
// For a deployment of one's own (clients/loadtest drives it and writes the report):
//   --url http://HOST:PORT[/PREFIX]   instead of --host and --port (PREFIX + /v1/render)
//   --scene-file PATH                 a user's scene instead of S1-S4; request i moves its first
//                                     light's x by |x| 1e-12 i (1e-12 i when x is 0)
//   --first N                         the index of the first request (default 0): runs against
//                                     a daemon that keeps its result cache start apart, or the
//                                     second run's scenes are the first's, answered from memory
//   --vary light|none                 none: every request the same scene (the result cache
//                                     answers all but the first); default light
//   --header "Name: value"            sent with every request (repeatable), e.g. a deadline
//   --samples PATH                    one CSV line per counted request: seconds since the
//                                     counting began (due time in the open loop, send time in
//                                     the closed one), latency ms, status (0: no answer), code,
//                                     Halfway-Cache
//
//   bench_load --port P --scene s1 --rate R [--seconds T] [--warmup W] [--connections M]
//       open loop: request i is due at start + i / R whatever happened to the ones before.
//       M connections (default 64) take due requests in order; latency is measured from when a
//       request was *due*, not from when a connection was free to send it, so a stalled server
//       shows as the queueing delay its clients would see (no coordinated omission: a slow
//       answer cannot hold back the clock of the requests behind it). `late_ms` reports how
//       far behind schedule the generator itself sent; it stays near zero while M suffices.
//
// Answers other than 200 are counted by status (503 is the daemon's full queue) and by status
// and problem code ("503 queue_full") and kept out of the latency figures; connection failures
// are counted as `failed`. The 200 answers are counted by Halfway-Cache (`miss` when rendered,
// `hit`, `joined`; `none` from a server that does not send it) in `cache`. Requests due (open) or
// answered (closed) in the first W seconds (default 1) are not counted. Prints one line of
// JSON on stdout for bench/load.py, and the generator's own CPU time, which shares this
// machine's cores with the daemon.

#include "standard_scenes.hpp"

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <sys/resource.h>
#include <thread>
#include <vector>

namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;
using clock_type = std::chrono::steady_clock;

struct options {
    std::string host = "127.0.0.1";
    std::string port;
    std::string prefix; // of --url: the path in front of /v1/render
    std::string scene = "s1";
    std::string scene_file;
    bool vary_light = true;
    std::vector<std::string> headers; // "Name: value"
    std::string samples;
    unsigned closed = 0; // connections of the closed loop
    double rate = 0;     // requests per second of the open loop
    unsigned connections = 64;
    double seconds = 5;
    double warmup = 1;
};

// One keep-alive connection, reopened after a failure.
class client {
public:
    explicit client(const options& o) : options_(o), stream_(ioc_) {}

    struct answer {
        unsigned status;
        std::string code;  // the problem document's, for an error answer that has one
        std::string cache; // Halfway-Cache: miss, hit (the result cache), joined (single flight)
    };

    // The answer, or nullopt when the connection failed.
    std::optional<answer> post(const std::string& body) {
        for (int attempt = 0; attempt < 2; ++attempt) {
            try {
                if (!open_) {
                    tcp::resolver resolver(ioc_);
                    stream_.connect(resolver.resolve(options_.host, options_.port));
                    stream_.socket().set_option(tcp::no_delay(true));
                    open_ = true;
                }
                http::request<http::string_body> request{http::verb::post,
                                                         options_.prefix + "/v1/render", 11};
                request.set(http::field::host, options_.host);
                request.set(http::field::content_type, "application/json");
                request.set(http::field::accept, "image/png");
                for (const auto& header : options_.headers) {
                    const auto colon = header.find(':');
                    request.set(header.substr(0, colon),
                                header.substr(header.find_first_not_of(' ', colon + 1)));
                }
                request.keep_alive(true);
                request.body() = body;
                request.prepare_payload();
                http::write(stream_, request);
                beast::flat_buffer buffer;
                http::response_parser<http::string_body> parser;
                parser.body_limit(std::uint64_t{1} << 30);
                http::read(stream_, buffer, parser);
                if (!parser.get().keep_alive()) {
                    close();
                }
                const auto& got = parser.get();
                return answer{got.result_int(),
                              got.result_int() == 200 ? std::string() : problem_code(got.body()),
                              std::string(got["Halfway-Cache"])};
            } catch (const std::exception&) {
                // A keep-alive connection the server closed since the last answer: one retry on
                // a new one; a second failure is the answer.
                close();
            }
        }
        return std::nullopt;
    }

private:
    static std::string problem_code(const std::string& body) {
        const auto document = nlohmann::json::parse(body, nullptr, false);
        if (document.is_object() && document.contains("code") && document["code"].is_string()) {
            return document["code"].get<std::string>();
        }
        return std::string();
    }

    void close() {
        beast::error_code ignored;
        stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
        stream_.close();
        open_ = false;
    }

    const options& options_;
    asio::io_context ioc_;
    beast::tcp_stream stream_;
    bool open_ = false;
};

struct sample {
    double at_s; // since counting began
    double latency_ms;
    unsigned status; // 0: no answer
    std::string code;
    std::string cache;
};

struct tally {
    std::mutex mutex;
    std::vector<double> latencies_ms; // of 200 answers
    std::map<unsigned, std::uint64_t> statuses;
    std::map<std::string, std::uint64_t> codes; // "503 queue_full"
    std::map<std::string, std::uint64_t> cache; // of 200 answers, by Halfway-Cache
    std::uint64_t failed = 0;
    double max_late_ms = 0;
    bool keep_samples = false;
    std::vector<sample> samples;

    void add(const std::optional<client::answer>& answer, double latency_ms, double late_ms,
             double at_s) {
        std::lock_guard lock(mutex);
        max_late_ms = std::max(max_late_ms, late_ms);
        if (keep_samples) {
            samples.push_back({at_s, latency_ms, answer ? answer->status : 0,
                               answer ? answer->code : std::string("connection_failed"),
                               answer ? answer->cache : std::string()});
        }
        if (!answer) {
            ++failed;
            return;
        }
        ++statuses[answer->status];
        if (answer->status == 200) {
            latencies_ms.push_back(latency_ms);
            ++cache[answer->cache.empty() ? std::string("none") : answer->cache];
        } else {
            ++codes[std::to_string(answer->status) + " " +
                    (answer->code.empty() ? std::string("(no problem document)") : answer->code)];
        }
    }
};

// The text of each request: S1-S4 or a user's scene, its light moved per request or not.
struct request_texts {
    halfway::bench::scene_text varied;
    std::string fixed; // when the light does not vary
    bool vary = true;

    std::uint64_t first = 0;

    std::string operator()(std::uint64_t i) const {
        return vary ? varied.request(first + i) : fixed;
    }
};

double ms_between(clock_type::time_point a, clock_type::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
}

// The nearest-rank percentile of a sorted, non-empty list.
double percentile(const std::vector<double>& sorted, double p) {
    const auto rank = static_cast<std::size_t>(std::ceil(p / 100 * double(sorted.size())));
    return sorted[std::min(sorted.size() - 1, rank == 0 ? 0 : rank - 1)];
}

double cpu_seconds() {
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    return double(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
           1e-6 * double(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

void closed_loop(const options& o, const request_texts& text, tally& out,
                 clock_type::time_point start) {
    std::atomic<std::uint64_t> next{0};
    const auto counted_from = start + std::chrono::duration<double>(o.warmup);
    const auto end = counted_from + std::chrono::duration<double>(o.seconds);
    std::vector<std::thread> threads;
    for (unsigned c = 0; c < o.closed; ++c) {
        threads.emplace_back([&] {
            client connection(o);
            while (clock_type::now() < end) {
                const std::string body = text(next++);
                const auto sent = clock_type::now();
                const auto answer = connection.post(body);
                const auto done = clock_type::now();
                if (done >= counted_from && done < end) {
                    out.add(answer, ms_between(sent, done), 0,
                            std::chrono::duration<double>(sent - counted_from).count());
                }
            }
        });
    }
    for (auto& t : threads) {
        t.join();
    }
}

void open_loop(const options& o, const request_texts& text, tally& out,
               clock_type::time_point start) {
    const auto total = static_cast<std::uint64_t>(std::floor((o.warmup + o.seconds) * o.rate));
    const auto first_counted = static_cast<std::uint64_t>(std::ceil(o.warmup * o.rate));
    std::atomic<std::uint64_t> next{0};
    std::vector<std::thread> threads;
    for (unsigned c = 0; c < o.connections; ++c) {
        threads.emplace_back([&] {
            client connection(o);
            for (std::uint64_t i = next++; i < total; i = next++) {
                const auto due = start + std::chrono::duration_cast<clock_type::duration>(
                                             std::chrono::duration<double>(double(i) / o.rate));
                const std::string body = text(i);
                std::this_thread::sleep_until(due);
                const auto sent = clock_type::now();
                const auto answer = connection.post(body);
                if (i >= first_counted) {
                    out.add(answer, ms_between(due, clock_type::now()), ms_between(due, sent),
                            (double(i) / o.rate) - o.warmup);
                }
            }
        });
    }
    for (auto& t : threads) {
        t.join();
    }
}

int usage() {
    std::fprintf(stderr,
                 "usage: bench_load (--port P [--host H] | --url http://HOST:PORT[/PREFIX])\n"
                 "         [--scene s1|s2|s3|s4 | --scene-file PATH] [--vary light|none]\n"
                 "         (--closed C | --rate R [--connections M]) [--seconds T] [--warmup W]\n"
                 "         [--first N] [--header 'Name: value']... [--samples PATH]\n"
                 "       bench_load [--scene s1|s2|s3|s4 | --scene-file PATH] --print N\n");
    return 2;
}

// http://HOST[:PORT][/PREFIX] into the options; false when it is not such a URL.
bool set_url(options& o, const std::string& url) {
    const std::string scheme = "http://";
    if (url.rfind(scheme, 0) != 0) {
        return false;
    }
    const auto rest = url.substr(scheme.size());
    const auto slash = rest.find('/');
    const auto authority = rest.substr(0, slash);
    o.prefix = slash == std::string::npos ? std::string() : rest.substr(slash);
    while (!o.prefix.empty() && o.prefix.back() == '/') {
        o.prefix.pop_back();
    }
    const auto colon = authority.rfind(':');
    o.host = authority.substr(0, colon);
    o.port = colon == std::string::npos ? std::string("80") : authority.substr(colon + 1);
    return !o.host.empty() && !o.port.empty();
}

// The user's scene with a hole at its first light's x, or a message saying why there is none.
std::optional<halfway::bench::scene_text> scene_from_file(const std::string& path,
                                                          std::string& why) {
    std::ifstream file(path, std::ios::binary);
    if (!file) {
        why = "cannot read " + path;
        return std::nullopt;
    }
    std::ostringstream text;
    text << file.rdbuf();
    // Ordered: the requests keep the file's key order.
    auto scene = nlohmann::ordered_json::parse(text.str(), nullptr, false);
    if (!scene.is_object()) {
        why = path + " is not a JSON object";
        return std::nullopt;
    }
    auto* position = scene.contains("lights") && scene["lights"].is_array() &&
                             !scene["lights"].empty() && scene["lights"][0].is_object() &&
                             scene["lights"][0].contains("position")
                         ? &scene["lights"][0]["position"]
                         : nullptr;
    if (!position || !position->is_array() || position->empty() || !(*position)[0].is_number()) {
        why = path + ": --vary light moves /lights/0/position/0, and the scene has none " +
              "(add a light, or --vary none)";
        return std::nullopt;
    }
    const double x = (*position)[0].get<double>();
    const std::string hole = "@@halfway_light_x@@";
    (*position)[0] = hole;
    const auto dumped = scene.dump();
    const auto at = dumped.find('"' + hole + '"');
    halfway::bench::scene_text split{dumped.substr(0, at), dumped.substr(at + hole.size() + 2)};
    split.light_x = x;
    // Relative, so that it survives the double's rounding at any x; small enough that 1e9
    // requests move the light by a thousandth of x.
    split.light_step = 1e-12 * (x == 0 ? 1 : std::abs(x));
    return split;
}

std::string read_file(const std::string& path) {
    std::ifstream file(path, std::ios::binary);
    std::ostringstream text;
    text << file.rdbuf();
    return text.str();
}

} // namespace

int main(int argc, char** argv) {
    options o;
    std::optional<std::uint64_t> print;
    std::uint64_t first = 0;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string key = argv[i];
        const std::string value = argv[i + 1];
        if (key == "--host") {
            o.host = value;
        } else if (key == "--port") {
            o.port = value;
        } else if (key == "--url") {
            if (!set_url(o, value)) {
                std::fprintf(stderr, "bench_load: --url %s: not http://HOST[:PORT][/PREFIX]\n",
                             value.c_str());
                return 2;
            }
        } else if (key == "--scene") {
            o.scene = value;
        } else if (key == "--scene-file") {
            o.scene_file = value;
        } else if (key == "--vary" && (value == "light" || value == "none")) {
            o.vary_light = value == "light";
        } else if (key == "--header" && value.find(':') != std::string::npos &&
                   value.find(':') > 0) {
            o.headers.push_back(value);
        } else if (key == "--first") {
            first = std::strtoull(value.c_str(), nullptr, 10);
        } else if (key == "--samples") {
            o.samples = value;
        } else if (key == "--closed") {
            o.closed = unsigned(std::max(0, std::atoi(value.c_str())));
        } else if (key == "--rate") {
            o.rate = std::atof(value.c_str());
        } else if (key == "--connections") {
            o.connections = unsigned(std::max(1, std::atoi(value.c_str())));
        } else if (key == "--seconds") {
            o.seconds = std::atof(value.c_str());
        } else if (key == "--warmup") {
            o.warmup = std::atof(value.c_str());
        } else if (key == "--print") {
            // The text of request N of the scene, for scripts that send it themselves.
            print = std::strtoull(value.c_str(), nullptr, 10);
        } else {
            return usage();
        }
    }
    request_texts text;
    text.vary = o.vary_light;
    text.first = first;
    if (o.scene_file.empty()) {
        text.varied = halfway::bench::standard_scene(o.scene);
        if (text.varied.before.empty()) {
            return usage();
        }
        text.fixed = text.varied.request(0);
    } else if (o.vary_light) {
        std::string why;
        auto split = scene_from_file(o.scene_file, why);
        if (!split) {
            std::fprintf(stderr, "bench_load: %s\n", why.c_str());
            return 2;
        }
        text.varied = std::move(*split);
    } else {
        text.fixed = read_file(o.scene_file);
        if (text.fixed.empty()) {
            std::fprintf(stderr, "bench_load: cannot read %s, or it is empty\n",
                         o.scene_file.c_str());
            return 2;
        }
    }
    if (print) {
        std::fputs(text(*print).c_str(), stdout);
        return 0;
    }
    if (o.port.empty() || (o.closed == 0) == (o.rate <= 0) || o.seconds <= 0 || o.warmup < 0) {
        return usage();
    }
    tally result;
    result.keep_samples = !o.samples.empty();
    const double cpu_before = cpu_seconds();
    const auto start = clock_type::now();
    if (o.closed > 0) {
        closed_loop(o, text, result, start);
    } else {
        open_loop(o, text, result, start);
    }
    const double cpu = cpu_seconds() - cpu_before;
    auto& l = result.latencies_ms;
    std::sort(l.begin(), l.end());
    if (!o.samples.empty()) {
        std::sort(result.samples.begin(), result.samples.end(),
                  [](const sample& a, const sample& b) { return a.at_s < b.at_s; });
        std::FILE* out = std::fopen(o.samples.c_str(), "w");
        if (!out) {
            std::fprintf(stderr, "bench_load: cannot write %s\n", o.samples.c_str());
            return 2;
        }
        std::fputs("at_s,latency_ms,status,code,cache\n", out);
        for (const auto& s : result.samples) {
            std::fprintf(out, "%.6f,%.3f,%u,%s,%s\n", s.at_s, s.latency_ms, s.status,
                         s.code.c_str(), s.cache.c_str());
        }
        std::fclose(out);
    }
    // JSON has no NaN: a run without a single 200 answer has no latencies to report.
    const auto ms = [&](double p) -> nlohmann::ordered_json {
        if (l.empty()) {
            return nullptr;
        }
        return std::round((p >= 100 ? l.back() : percentile(l, p)) * 1000) / 1000;
    };
    nlohmann::ordered_json statuses = nlohmann::ordered_json::object();
    for (const auto& [status, count] : result.statuses) {
        statuses[std::to_string(status)] = count;
    }
    nlohmann::ordered_json report = {
        {"scene", o.scene_file.empty() ? o.scene : o.scene_file},
        {"vary", o.vary_light ? "light" : "none"},
        {"first", first},
        {"url", "http://" + o.host + ":" + o.port + o.prefix + "/v1/render"},
        {"mode", o.closed > 0 ? "closed" : "open"},
        {"closed", o.closed},
        {"rate", o.rate},
        {"seconds", o.seconds},
        {"ok", l.size()},
        {"throughput", double(l.size()) / o.seconds},
        {"p50_ms", ms(50)},
        {"p90_ms", ms(90)},
        {"p99_ms", ms(99)},
        {"p999_ms", ms(99.9)},
        {"max_ms", ms(100)},
        {"statuses", statuses},
        {"codes", result.codes},
        {"cache", result.cache},
        {"failed", result.failed},
        {"late_ms", result.max_late_ms},
        {"generator_cpu_s", cpu},
    };
    std::printf("%s\n", report.dump().c_str());
    return 0;
}
