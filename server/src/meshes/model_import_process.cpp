#include "ops/sanitizer_build.hpp"

#include <halfway/server/meshes/model_import_process.hpp>

#include <algorithm>
#include <array>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

namespace halfway::server {
namespace {

// AddressSanitizer reserves terabytes of shadow address space: an address-space limit would
// make the importer fail to start.
constexpr bool address_limit_possible = !built_with_address_sanitizer;

// The importer's exit statuses (tools/import/import_worker_main.cpp).
constexpr int exit_refused = 1;
constexpr int exit_out_of_memory = 3;
// What the child exits with when exec fails; the errno goes through the status pipe.
constexpr int exit_not_started = 127;

constexpr std::size_t kept_stderr_bytes = 2048;

// Closed on every exit path of run_model_import.
class descriptor {
public:
    descriptor() = default;
    explicit descriptor(int fd) : fd_(fd) {}
    descriptor(const descriptor&) = delete;
    descriptor& operator=(const descriptor&) = delete;
    ~descriptor() { reset(); }
    int get() const { return fd_; }
    void reset(int fd = -1) {
        if (fd_ >= 0) {
            ::close(fd_);
        }
        fd_ = fd;
    }

private:
    int fd_ = -1;
};

bool set_nonblocking(int fd) {
    const int flags = ::fcntl(fd, F_GETFL);
    return flags >= 0 && ::fcntl(fd, F_SETFL, flags | O_NONBLOCK) == 0;
}

// In the child, between fork and exec: async-signal-safe calls only (no allocation, no lock),
// everything they use prepared by the parent before fork.
struct child_plan {
    int stdin_fd, stdout_fd, stderr_fd, status_fd;
    const char* program;
    char* const* argv;
    bool limit_memory;
    rlimit memory;
    rlimit cpu;
    sigset_t no_signals_blocked;
    int highest_fd; // for the close loop where close_range is missing
};

[[noreturn]] void become_importer(const child_plan& plan) {
    // The daemon's threads may block signals; the importer starts with none blocked and
    // SIGPIPE at its default (an ignored disposition survives exec).
    ::sigprocmask(SIG_SETMASK, &plan.no_signals_blocked, nullptr);
    struct sigaction default_action {};
    default_action.sa_handler = SIG_DFL;
    ::sigaction(SIGPIPE, &default_action, nullptr);
    if (::dup2(plan.stdin_fd, STDIN_FILENO) < 0 || ::dup2(plan.stdout_fd, STDOUT_FILENO) < 0 ||
        ::dup2(plan.stderr_fd, STDERR_FILENO) < 0) {
        const int error = errno;
        [[maybe_unused]] auto written = ::write(plan.status_fd, &error, sizeof error);
        ::_exit(exit_not_started);
    }
    // Nothing else of the daemon's (its sockets, the GL driver's descriptors) reaches the
    // importer: the status pipe moves to fd 3, close-on-exec (exec itself closes it), and
    // every descriptor above it is closed.
    int status_fd = plan.status_fd;
    if (status_fd != 3) {
        status_fd = ::dup2(plan.status_fd, 3) == 3 ? 3 : plan.status_fd;
        ::fcntl(status_fd, F_SETFD, FD_CLOEXEC);
    }
    const int first_closed = status_fd + 1;
#ifdef SYS_close_range
    if (::syscall(SYS_close_range, static_cast<unsigned>(first_closed), ~0u, 0) != 0)
#endif
    {
        for (int fd = first_closed; fd <= plan.highest_fd; ++fd) {
            ::close(fd);
        }
    }
    if (plan.limit_memory) {
        ::setrlimit(RLIMIT_AS, &plan.memory);
    }
    ::setrlimit(RLIMIT_CPU, &plan.cpu);
    ::execv(plan.program, plan.argv);
    const int error = errno;
    [[maybe_unused]] auto written = ::write(status_fd, &error, sizeof error);
    ::_exit(exit_not_started);
}

std::string trimmed(std::string text) {
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r' || text.back() == ' ')) {
        text.pop_back();
    }
    return text;
}

std::string timeout_words(const model_import_bounds& bounds) {
    return "--import-timeout-ms=" + std::to_string(bounds.timeout.count());
}

std::string memory_words(const model_import_bounds& bounds) {
    return "--import-memory-mib=" + std::to_string(bounds.memory_mib);
}

} // namespace

bool address_space_bound_applies() {
    return address_limit_possible;
}

model_import_outcome run_model_import(const model_import_bounds& bounds, std::string_view format,
                                      std::string_view model) {
    using clock = std::chrono::steady_clock;
    model_import_outcome out;
    const auto started = clock::now();
    const auto deadline = started + bounds.timeout;

    // stdin is one end of a socket pair, not a pipe: send() with MSG_NOSIGNAL reports a child
    // that stopped reading as EPIPE, where a pipe's write would raise SIGPIPE in the daemon.
    int input[2], output[2], errors[2], status[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, input) != 0) {
        out.message = std::string("cannot make the importer's stdin: ") + std::strerror(errno);
        return out;
    }
    descriptor input_parent(input[0]), input_child(input[1]);
    if (::pipe2(output, O_CLOEXEC) != 0) {
        out.message = std::string("cannot make the importer's stdout: ") + std::strerror(errno);
        return out;
    }
    descriptor output_parent(output[0]), output_child(output[1]);
    if (::pipe2(errors, O_CLOEXEC) != 0) {
        out.message = std::string("cannot make the importer's stderr: ") + std::strerror(errno);
        return out;
    }
    descriptor errors_parent(errors[0]), errors_child(errors[1]);
    if (::pipe2(status, O_CLOEXEC) != 0) {
        out.message =
            std::string("cannot make the importer's status pipe: ") + std::strerror(errno);
        return out;
    }
    descriptor status_parent(status[0]), status_child(status[1]);

    std::vector<std::string> arguments{bounds.program, "--format", std::string(format),
                                       "--max-face-vertices",
                                       std::to_string(bounds.max_face_vertices)};
    std::vector<char*> argv;
    for (auto& argument : arguments) {
        argv.push_back(argument.data());
    }
    argv.push_back(nullptr);

    child_plan plan{};
    plan.stdin_fd = input_child.get();
    plan.stdout_fd = output_child.get();
    plan.stderr_fd = errors_child.get();
    plan.status_fd = status_child.get();
    plan.program = bounds.program.c_str();
    plan.argv = argv.data();
    plan.limit_memory = bounds.memory_mib > 0 && address_limit_possible;
    const rlim_t memory_bytes = static_cast<rlim_t>(bounds.memory_mib) << 20;
    plan.memory = {memory_bytes, memory_bytes};
    const auto cpu_seconds =
        static_cast<rlim_t>(std::max<std::int64_t>(1, (bounds.timeout.count() + 999) / 1000));
    plan.cpu = {cpu_seconds, cpu_seconds + 1};
    sigemptyset(&plan.no_signals_blocked);
    plan.highest_fd = static_cast<int>(std::min<long>(::sysconf(_SC_OPEN_MAX), 65536));

    const pid_t child = ::fork();
    if (child < 0) {
        out.message = std::string("cannot start the importer: ") + std::strerror(errno);
        return out;
    }
    if (child == 0) {
        become_importer(plan);
    }
    input_child.reset();
    output_child.reset();
    errors_child.reset();
    status_child.reset();

    // exec closes the status pipe (EOF, nothing read) or the child writes its errno.
    int exec_error = 0;
    ssize_t status_read = 0;
    do {
        status_read = ::read(status_parent.get(), &exec_error, sizeof exec_error);
    } while (status_read < 0 && errno == EINTR);
    if (status_read == static_cast<ssize_t>(sizeof exec_error)) {
        int ignored = 0;
        while (::waitpid(child, &ignored, 0) < 0 && errno == EINTR) {
        }
        out.message =
            "the importer " + bounds.program + " could not be run: " + std::strerror(exec_error);
        return out;
    }

    set_nonblocking(input_parent.get());
    set_nonblocking(output_parent.get());
    set_nonblocking(errors_parent.get());
    std::size_t sent = 0;
    std::string said;
    bool timed_out = false;
    bool output_too_large = false;
    std::array<char, 1 << 16> buffer{};
    if (model.empty()) {
        input_parent.reset();
    }
    while (output_parent.get() >= 0 || errors_parent.get() >= 0) {
        const auto left =
            std::chrono::duration_cast<std::chrono::milliseconds>(deadline - clock::now()).count();
        if (left <= 0) {
            timed_out = true;
            break;
        }
        std::array<pollfd, 3> watched{};
        nfds_t count = 0;
        if (input_parent.get() >= 0) {
            watched[count++] = {input_parent.get(), POLLOUT, 0};
        }
        if (output_parent.get() >= 0) {
            watched[count++] = {output_parent.get(), POLLIN, 0};
        }
        if (errors_parent.get() >= 0) {
            watched[count++] = {errors_parent.get(), POLLIN, 0};
        }
        const int ready =
            ::poll(watched.data(), count, static_cast<int>(std::min<long>(left, 1000)));
        if (ready < 0 && errno != EINTR) {
            out.message = std::string("cannot wait for the importer: ") + std::strerror(errno);
            timed_out = true; // kill it below
            break;
        }
        if (ready <= 0) {
            continue;
        }
        for (nfds_t i = 0; i < count; ++i) {
            const pollfd& entry = watched[i];
            if (entry.revents == 0) {
                continue;
            }
            if (entry.fd == input_parent.get()) {
                const ssize_t n =
                    ::send(entry.fd, model.data() + sent,
                           std::min<std::size_t>(model.size() - sent, 1 << 16), MSG_NOSIGNAL);
                if (n > 0) {
                    sent += static_cast<std::size_t>(n);
                }
                // All sent (EOF for the importer), or it stopped reading (its answer says why).
                if (sent == model.size() || (n < 0 && errno != EAGAIN && errno != EINTR)) {
                    input_parent.reset();
                }
                continue;
            }
            const bool is_output = entry.fd == output_parent.get();
            const ssize_t n = ::read(entry.fd, buffer.data(), buffer.size());
            if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
                continue;
            }
            if (n <= 0) {
                (is_output ? output_parent : errors_parent).reset();
                continue;
            }
            if (is_output) {
                out.mesh_json.append(buffer.data(), static_cast<std::size_t>(n));
                if (out.mesh_json.size() > bounds.max_output_bytes) {
                    output_too_large = true;
                }
            } else if (said.size() < kept_stderr_bytes) {
                said.append(buffer.data(), std::min<std::size_t>(static_cast<std::size_t>(n),
                                                                 kept_stderr_bytes - said.size()));
            }
        }
        if (output_too_large) {
            break;
        }
    }
    input_parent.reset();
    output_parent.reset();
    errors_parent.reset();

    // Both outputs are closed: the importer is exiting, or it closed them and runs on. It gets
    // until the deadline either way.
    int wait_status = 0;
    bool killed = false;
    for (;;) {
        if ((timed_out || output_too_large || clock::now() >= deadline) && !killed) {
            ::kill(child, SIGKILL);
            killed = true;
            timed_out = timed_out || (!output_too_large && clock::now() >= deadline);
        }
        const pid_t waited = ::waitpid(child, &wait_status, killed ? 0 : WNOHANG);
        if (waited == child) {
            break;
        }
        if (waited < 0 && errno != EINTR) {
            break;
        }
        if (waited == 0) {
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
    }

    said = trimmed(std::move(said));
    out.result = model_import_outcome::kind::bounded;
    if (output_too_large) {
        out.mesh_json.clear();
        out.message = "the imported mesh is larger than --import-max-output-bytes=" +
                      std::to_string(bounds.max_output_bytes) + " bytes of JSON";
        return out;
    }
    if (timed_out) {
        out.mesh_json.clear();
        out.message =
            "the importer took longer than " + timeout_words(bounds) + " and was killed (signal 9)";
        return out;
    }
    if (WIFSIGNALED(wait_status)) {
        const int signal = WTERMSIG(wait_status);
        out.mesh_json.clear();
        if (signal == SIGXCPU || signal == SIGKILL) {
            out.message = "the importer was killed by signal " + std::to_string(signal) +
                          " (its CPU-time bound, " + timeout_words(bounds) + ")";
        } else {
            out.message = "the importer was killed by signal " + std::to_string(signal) + " (" +
                          strsignal(signal) + ") reading the model: the file is malformed, or " +
                          "it needed more memory than " + memory_words(bounds);
        }
        return out;
    }
    const int exit_status = WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : -1;
    if (exit_status == 0) {
        out.result = model_import_outcome::kind::imported;
        return out;
    }
    out.mesh_json.clear();
    if (exit_status == exit_refused) {
        out.result = model_import_outcome::kind::refused;
        out.message = said.empty() ? std::string("the importer refused the model") : said;
    } else if (exit_status == exit_out_of_memory) {
        out.message = "the importer ran out of memory (more than " + memory_words(bounds) + ")";
    } else {
        out.message = "the importer failed (exit status " + std::to_string(exit_status) + ")" +
                      (said.empty() ? std::string() : ": " + said);
    }
    return out;
}

std::optional<std::string_view> model_format_of_media_type(std::string_view content_type) {
    const auto semicolon = content_type.find(';');
    std::string type(content_type.substr(0, semicolon));
    while (!type.empty() && (type.back() == ' ' || type.back() == '\t')) {
        type.pop_back();
    }
    const auto first = type.find_first_not_of(" \t");
    type = first == std::string::npos ? std::string() : type.substr(first);
    std::transform(type.begin(), type.end(), type.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    static constexpr std::array<std::pair<std::string_view, std::string_view>, 5> formats{{
        {"model/obj", "obj"},
        {"model/gltf-binary", "glb"},
        {"model/gltf+json", "gltf"},
        {"model/stl", "stl"},
        {"application/ply", "ply"},
    }};
    for (const auto& [media_type, format] : formats) {
        if (type == media_type) {
            return format;
        }
    }
    return std::nullopt;
}

std::string default_importer_path() {
    std::error_code error;
    const auto self = std::filesystem::read_symlink("/proc/self/exe", error);
    if (error) {
        return {};
    }
    const auto folder = self.parent_path();
    for (const auto& candidate :
         {folder / "halfway-import-worker", folder / ".." / "tools" / "halfway-import-worker"}) {
        if (::access(candidate.c_str(), X_OK) == 0 &&
            std::filesystem::is_regular_file(candidate, error)) {
            return candidate.lexically_normal().string();
        }
    }
    return {};
}

} // namespace halfway::server
