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
//   bench_load --port P --scene s1 --rate R [--seconds T] [--warmup W] [--connections M]
//       open loop: request i is due at start + i / R whatever happened to the ones before.
//       M connections (default 64) take due requests in order; latency is measured from when a
//       request was *due*, not from when a connection was free to send it, so a stalled server
//       shows as the queueing delay its clients would see (no coordinated omission: a slow
//       answer cannot hold back the clock of the requests behind it). `late_ms` reports how
//       far behind schedule the generator itself sent; it stays near zero while M suffices.
//
// Answers other than 200 are counted by status (503 is the daemon's full queue) and kept out
// of the latency figures; connection failures are counted as `failed`. Requests due (open) or
// answered (closed) in the first W seconds (default 1) are not counted. Prints one line of
// JSON on stdout for bench/load.py, and the generator's own CPU time, which shares this
// machine's cores with the daemon.

#include "standard_scenes.hpp"

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <optional>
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
    std::string scene = "s1";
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

    // The status of the answer, or nullopt when the connection failed.
    std::optional<unsigned> post(const std::string& body) {
        for (int attempt = 0; attempt < 2; ++attempt) {
            try {
                if (!open_) {
                    tcp::resolver resolver(ioc_);
                    stream_.connect(resolver.resolve(options_.host, options_.port));
                    stream_.socket().set_option(tcp::no_delay(true));
                    open_ = true;
                }
                http::request<http::string_body> request{http::verb::post, "/v1/render", 11};
                request.set(http::field::host, options_.host);
                request.set(http::field::content_type, "application/json");
                request.set(http::field::accept, "image/png");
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
                return parser.get().result_int();
            } catch (const std::exception&) {
                // A keep-alive connection the server closed since the last answer: one retry on
                // a new one; a second failure is the answer.
                close();
            }
        }
        return std::nullopt;
    }

private:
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

struct tally {
    std::mutex mutex;
    std::vector<double> latencies_ms; // of 200 answers
    std::map<unsigned, std::uint64_t> statuses;
    std::uint64_t failed = 0;
    double max_late_ms = 0;

    void add(std::optional<unsigned> status, double latency_ms, double late_ms) {
        std::lock_guard lock(mutex);
        max_late_ms = std::max(max_late_ms, late_ms);
        if (!status) {
            ++failed;
            return;
        }
        ++statuses[*status];
        if (*status == 200) {
            latencies_ms.push_back(latency_ms);
        }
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

void closed_loop(const options& o, const halfway::bench::scene_text& text, tally& out,
                 clock_type::time_point start) {
    std::atomic<std::uint64_t> next{0};
    const auto counted_from = start + std::chrono::duration<double>(o.warmup);
    const auto end = counted_from + std::chrono::duration<double>(o.seconds);
    std::vector<std::thread> threads;
    for (unsigned c = 0; c < o.closed; ++c) {
        threads.emplace_back([&] {
            client connection(o);
            while (clock_type::now() < end) {
                const std::string body = text.request(next++);
                const auto sent = clock_type::now();
                const auto status = connection.post(body);
                const auto done = clock_type::now();
                if (done >= counted_from && done < end) {
                    out.add(status, ms_between(sent, done), 0);
                }
            }
        });
    }
    for (auto& t : threads) {
        t.join();
    }
}

void open_loop(const options& o, const halfway::bench::scene_text& text, tally& out,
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
                const std::string body = text.request(i);
                std::this_thread::sleep_until(due);
                const auto sent = clock_type::now();
                const auto status = connection.post(body);
                if (i >= first_counted) {
                    out.add(status, ms_between(due, clock_type::now()), ms_between(due, sent));
                }
            }
        });
    }
    for (auto& t : threads) {
        t.join();
    }
}

int usage() {
    std::fprintf(stderr, "usage: bench_load --port P [--host H] [--scene s1|s2|s3|s4] "
                         "(--closed C | --rate R [--connections M]) [--seconds T] [--warmup W]\n"
                         "       bench_load [--scene s1|s2|s3|s4] --print N\n");
    return 2;
}

} // namespace

int main(int argc, char** argv) {
    options o;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string key = argv[i];
        const std::string value = argv[i + 1];
        if (key == "--host") {
            o.host = value;
        } else if (key == "--port") {
            o.port = value;
        } else if (key == "--scene") {
            o.scene = value;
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
            const auto text = halfway::bench::standard_scene(o.scene);
            if (text.before.empty()) {
                return usage();
            }
            std::fputs(text.request(std::strtoull(value.c_str(), nullptr, 10)).c_str(), stdout);
            return 0;
        } else {
            return usage();
        }
    }
    const halfway::bench::scene_text text = halfway::bench::standard_scene(o.scene);
    if (o.port.empty() || text.before.empty() || (o.closed == 0) == (o.rate <= 0) ||
        o.seconds <= 0 || o.warmup < 0) {
        return usage();
    }
    tally result;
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
    std::string statuses;
    for (const auto& [status, count] : result.statuses) {
        statuses += (statuses.empty() ? "" : ", ") + ("\"" + std::to_string(status) + "\": ") +
                    std::to_string(count);
    }
    // JSON has no NaN: a run without a single 200 answer has no latencies to report.
    const auto ms = [&](double p) {
        if (l.empty()) {
            return std::string("null");
        }
        char out[32];
        std::snprintf(out, sizeof out, "%.3f", p >= 100 ? l.back() : percentile(l, p));
        return std::string(out);
    };
    std::printf("{\"scene\": \"%s\", \"mode\": \"%s\", \"closed\": %u, \"rate\": %.3f, "
                "\"seconds\": %.3f, \"ok\": %zu, \"throughput\": %.3f, \"p50_ms\": %s, "
                "\"p90_ms\": %s, \"p99_ms\": %s, \"p999_ms\": %s, \"max_ms\": %s, "
                "\"statuses\": {%s}, \"failed\": %llu, \"late_ms\": %.3f, "
                "\"generator_cpu_s\": %.3f}\n",
                o.scene.c_str(), o.closed > 0 ? "closed" : "open", o.closed, o.rate, o.seconds,
                l.size(), double(l.size()) / o.seconds, ms(50).c_str(), ms(90).c_str(),
                ms(99).c_str(), ms(99.9).c_str(), ms(100).c_str(), statuses.c_str(),
                static_cast<unsigned long long>(result.failed), result.max_late_ms, cpu);
    return 0;
}
