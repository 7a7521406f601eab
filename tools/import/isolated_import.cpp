#include "isolated_import.hpp"

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <new>
#include <poll.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

namespace halfway::importer {
namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool address_limit_possible = false;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool address_limit_possible = false;
#else
constexpr bool address_limit_possible = true;
#endif
#else
constexpr bool address_limit_possible = true;
#endif

// The child's message channel: one status byte ('+' scene follows, '-' error text follows),
// then the summary line and the scene, or the error text.
void write_all(int fd, std::string_view bytes) {
    while (!bytes.empty()) {
        const ssize_t n = ::write(fd, bytes.data(), bytes.size());
        if (n < 0 && errno == EINTR) {
            continue;
        }
        if (n <= 0) {
            _exit(3);
        }
        bytes.remove_prefix(static_cast<std::size_t>(n));
    }
}

[[noreturn]] void run_child(int fd, const std::string& path, const import_options& options,
                            const isolation_bounds& bounds) {
    if (bounds.max_memory_mib > 0 && address_limit_possible) {
        const rlim_t bytes = static_cast<rlim_t>(bounds.max_memory_mib) << 20;
        const rlimit memory{bytes, bytes};
        setrlimit(RLIMIT_AS, &memory);
    }
    const rlimit cpu{static_cast<rlim_t>(bounds.max_cpu_seconds),
                     static_cast<rlim_t>(bounds.max_cpu_seconds + 1)};
    setrlimit(RLIMIT_CPU, &cpu);
    std::string message;
    try {
        const auto result = import_model_file(path, options);
        message = "+" + std::to_string(result.summary.objects) + " " +
                  std::to_string(result.summary.triangles) + " " +
                  std::to_string(result.summary.materials) + "\n" + result.scene.dump();
    } catch (const std::bad_alloc&) {
        message = "-ran out of memory";
    } catch (const std::exception& error) {
        message = std::string("-") + error.what();
    }
    // Assimp turns the std::bad_alloc of a reader into its error text.
    if (message.find("bad_alloc") != std::string::npos) {
        message = "-ran out of memory";
    }
    if (message == "-ran out of memory") {
        message += " (more than --max-memory-mb=" + std::to_string(bounds.max_memory_mib) + ")";
    }
    write_all(fd, message);
    _exit(0);
}

// Reads the child's answer from `fd` until it closes it, or waiting fails; true when the
// deadline came first.
bool read_until_closed(int fd, std::chrono::steady_clock::time_point deadline,
                       std::string& received) {
    char buffer[1 << 16];
    for (;;) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                              deadline - std::chrono::steady_clock::now())
                              .count();
        if (left <= 0) {
            return true;
        }
        pollfd watch{fd, POLLIN, 0};
        const int ready = poll(&watch, 1, static_cast<int>(left));
        if (ready < 0 && errno == EINTR) {
            continue;
        }
        if (ready <= 0) {
            return ready == 0;
        }
        const ssize_t n = read(fd, buffer, sizeof buffer);
        if (n < 0 && errno == EINTR) {
            continue;
        }
        if (n <= 0) {
            return false;
        }
        received.append(buffer, static_cast<std::size_t>(n));
    }
}

// The result of a child that ended with wait `status` after sending `received`: "+OBJECTS
// TRIANGLES MATERIALS\nSCENE" on success, "-REASON" on a refusal.
void judge(const isolation_bounds& bounds, bool timed_out, int status, const std::string& received,
           isolated_result& out) {
    const std::string seconds = std::to_string(bounds.max_cpu_seconds);
    if (timed_out) {
        out.error = "the importer took longer than " + std::to_string(wall_limit(bounds).count()) +
                    " s of wall-clock time (4 x --max-cpu-seconds=" + seconds +
                    " + 10 s) and was stopped";
    } else if (WIFSIGNALED(status)) {
        const int signal = WTERMSIG(status);
        if (signal == SIGXCPU || signal == SIGKILL) {
            out.error = "the importer used more than --max-cpu-seconds=" + seconds +
                        " of CPU time and was stopped";
        } else {
            out.error = std::string("the importer crashed reading the file (") + strsignal(signal) +
                        "); the file is malformed";
        }
    } else if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || received.empty()) {
        out.error = "the importer failed (exit status " + std::to_string(WEXITSTATUS(status)) + ")";
    } else if (received[0] == '-') {
        out.error = received.substr(1);
    } else {
        const auto newline = received.find('\n');
        if (received[0] != '+' || newline == std::string::npos) {
            out.error = "the importer's answer is malformed";
            return;
        }
        const std::string counts = received.substr(1, newline - 1);
        unsigned long long objects = 0, triangles = 0, materials = 0;
        if (std::sscanf(counts.c_str(), "%llu %llu %llu", &objects, &triangles, &materials) != 3) {
            out.error = "the importer's answer is malformed";
            return;
        }
        out.summary = {objects, triangles, materials};
        out.scene_text = received.substr(newline + 1);
        out.ok = true;
    }
}

} // namespace

std::chrono::seconds wall_limit(const isolation_bounds& bounds) {
    return std::chrono::seconds(4 * bounds.max_cpu_seconds + 10);
}

isolated_result import_isolated(const std::string& path, const import_options& options,
                                const isolation_bounds& bounds) {
    isolated_result out;
    int channel[2];
    if (pipe(channel) != 0) {
        out.error = std::string("cannot make a pipe: ") + std::strerror(errno);
        return out;
    }
    const pid_t child = fork();
    if (child < 0) {
        out.error = std::string("cannot fork the importer: ") + std::strerror(errno);
        close(channel[0]);
        close(channel[1]);
        return out;
    }
    if (child == 0) {
        close(channel[0]);
        run_child(channel[1], path, options, bounds);
    }
    close(channel[1]);

    const auto deadline = std::chrono::steady_clock::now() + wall_limit(bounds);
    std::string received;
    const bool timed_out = read_until_closed(channel[0], deadline, received);
    close(channel[0]);
    if (timed_out) {
        kill(child, SIGKILL);
    }
    int status = 0;
    while (waitpid(child, &status, 0) < 0 && errno == EINTR) {
    }

    judge(bounds, timed_out, status, received, out);
    return out;
}

} // namespace halfway::importer
