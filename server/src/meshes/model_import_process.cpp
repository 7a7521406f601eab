#include "ops/sanitizer_build.hpp"

#include <halfway/server/meshes/model_import_process.hpp>

#include <algorithm>
#include <array>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <optional>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <utility>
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

// A file descriptor, closed on every exit path.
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

// The four channels to the importer, each end closed on every exit path: stdin is one end of a
// socket pair, not a pipe, so that send() with MSG_NOSIGNAL reports a child that stopped
// reading as EPIPE, where a pipe's write would raise SIGPIPE in the daemon; the status pipe
// carries exec's errno (exec closes it: EOF, nothing read, when the program started).
struct importer_channels {
    descriptor input_parent, input_child;
    descriptor output_parent, output_child;
    descriptor errors_parent, errors_child;
    descriptor status_parent, status_child;

    // The parent's ends only, once the child has its own.
    void close_child_ends() {
        input_child.reset();
        output_child.reset();
        errors_child.reset();
        status_child.reset();
    }
};

// Opens every channel, or says why one could not be made.
std::optional<std::string> open_channels(importer_channels& channels) {
    int pair[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, pair) != 0) {
        return std::string("cannot make the importer's stdin: ") + std::strerror(errno);
    }
    channels.input_parent.reset(pair[0]);
    channels.input_child.reset(pair[1]);
    const std::array<std::pair<descriptor*, descriptor*>, 3> pipes{{
        {&channels.output_parent, &channels.output_child},
        {&channels.errors_parent, &channels.errors_child},
        {&channels.status_parent, &channels.status_child},
    }};
    constexpr std::array<const char*, 3> names{"stdout", "stderr", "status pipe"};
    for (std::size_t i = 0; i < pipes.size(); ++i) {
        if (::pipe2(pair, O_CLOEXEC) != 0) {
            return std::string("cannot make the importer's ") + names[i] + ": " +
                   std::strerror(errno);
        }
        pipes[i].first->reset(pair[0]);
        pipes[i].second->reset(pair[1]);
    }
    return std::nullopt;
}

// Everything the child needs between fork and exec, prepared before fork. `arguments` must
// outlive the plan (argv points into it).
child_plan plan_child(const model_import_bounds& bounds, const importer_channels& channels,
                      std::vector<std::string>& arguments, std::vector<char*>& argv) {
    for (auto& argument : arguments) {
        argv.push_back(argument.data());
    }
    argv.push_back(nullptr);
    child_plan plan{};
    plan.stdin_fd = channels.input_child.get();
    plan.stdout_fd = channels.output_child.get();
    plan.stderr_fd = channels.errors_child.get();
    plan.status_fd = channels.status_child.get();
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
    return plan;
}

// The errno exec failed with, read from the status pipe; 0 when the program started.
int exec_error_of(const descriptor& status_parent) {
    int exec_error = 0;
    ssize_t status_read = 0;
    do {
        status_read = ::read(status_parent.get(), &exec_error, sizeof exec_error);
    } while (status_read < 0 && errno == EINTR);
    return status_read == static_cast<ssize_t>(sizeof exec_error) ? exec_error : 0;
}

// What the exchange with a running importer ended with.
struct exchange_end {
    std::string said; // the start of its stderr
    bool timed_out = false;
    bool output_too_large = false;
    std::string wait_error; // poll failed: why (the importer is then killed as if timed out)
};

// Sends the next piece of the model to the importer's stdin; closes it when all is sent (EOF
// for the importer) or the importer stopped reading (its answer says why).
void feed(descriptor& input, std::string_view model, std::size_t& sent) {
    const ssize_t n = ::send(input.get(), model.data() + sent,
                             std::min<std::size_t>(model.size() - sent, 1 << 16), MSG_NOSIGNAL);
    if (n > 0) {
        sent += static_cast<std::size_t>(n);
    }
    if (sent == model.size() || (n < 0 && errno != EAGAIN && errno != EINTR)) {
        input.reset();
    }
}

// Reads what the importer wrote to stdout (into `mesh_json`, up to its bound) or to stderr
// (the start of it, into end.said); closes the channel at its end.
void drain(descriptor& channel, bool is_output, const model_import_bounds& bounds,
           std::array<char, 1 << 16>& buffer, std::string& mesh_json, exchange_end& end) {
    const ssize_t n = ::read(channel.get(), buffer.data(), buffer.size());
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
        return;
    }
    if (n <= 0) {
        channel.reset();
        return;
    }
    if (is_output) {
        mesh_json.append(buffer.data(), static_cast<std::size_t>(n));
        if (mesh_json.size() > bounds.max_output_bytes) {
            end.output_too_large = true;
        }
    } else if (end.said.size() < kept_stderr_bytes) {
        end.said.append(buffer.data(), std::min<std::size_t>(static_cast<std::size_t>(n),
                                                             kept_stderr_bytes - end.said.size()));
    }
}

// Feeds the model to the importer's stdin and reads its stdout into `mesh_json` and its
// stderr until both close, the deadline passes or the output passes its bound.
exchange_end exchange_with_importer(importer_channels& channels, std::string_view model,
                                    const model_import_bounds& bounds,
                                    std::chrono::steady_clock::time_point deadline,
                                    std::string& mesh_json) {
    descriptor& input = channels.input_parent;
    descriptor& output = channels.output_parent;
    descriptor& errors = channels.errors_parent;
    set_nonblocking(input.get());
    set_nonblocking(output.get());
    set_nonblocking(errors.get());
    exchange_end end;
    std::size_t sent = 0;
    std::array<char, 1 << 16> buffer{};
    if (model.empty()) {
        input.reset();
    }
    while (output.get() >= 0 || errors.get() >= 0) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                              deadline - std::chrono::steady_clock::now())
                              .count();
        if (left <= 0) {
            end.timed_out = true;
            break;
        }
        std::array<pollfd, 3> watched{};
        nfds_t count = 0;
        if (input.get() >= 0) {
            watched[count++] = {input.get(), POLLOUT, 0};
        }
        if (output.get() >= 0) {
            watched[count++] = {output.get(), POLLIN, 0};
        }
        if (errors.get() >= 0) {
            watched[count++] = {errors.get(), POLLIN, 0};
        }
        const int ready =
            ::poll(watched.data(), count, static_cast<int>(std::min<long>(left, 1000)));
        if (ready < 0 && errno != EINTR) {
            end.wait_error = std::string("cannot wait for the importer: ") + std::strerror(errno);
            end.timed_out = true; // killed by the caller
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
            if (entry.fd == input.get()) {
                feed(input, model, sent);
            } else {
                drain(entry.fd == output.get() ? output : errors, entry.fd == output.get(), bounds,
                      buffer, mesh_json, end);
            }
        }
        if (end.output_too_large) {
            break;
        }
    }
    input.reset();
    output.reset();
    errors.reset();
    return end;
}

// Waits for the importer to exit, killing it once the exchange was cut short or the deadline
// passes: both outputs are closed, so it is exiting, or it closed them and runs on, and it gets
// until the deadline either way. Returns its wait status.
int reap(pid_t child, std::chrono::steady_clock::time_point deadline, exchange_end& end) {
    int wait_status = 0;
    bool killed = false;
    for (;;) {
        const bool past_deadline = std::chrono::steady_clock::now() >= deadline;
        if ((end.timed_out || end.output_too_large || past_deadline) && !killed) {
            ::kill(child, SIGKILL);
            killed = true;
            end.timed_out = end.timed_out || (!end.output_too_large && past_deadline);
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
    return wait_status;
}

// The outcome of an importer that has exited with `wait_status` after `end`; `out` holds what
// it wrote to stdout.
void judge(const model_import_bounds& bounds, const exchange_end& end, int wait_status,
           model_import_outcome& out) {
    const std::string said = trimmed(end.said);
    out.result = model_import_outcome::kind::bounded;
    if (end.output_too_large) {
        out.mesh_json.clear();
        out.message = "the imported mesh is larger than --import-max-output-bytes=" +
                      std::to_string(bounds.max_output_bytes) + " bytes of JSON";
        return;
    }
    if (end.timed_out) {
        out.mesh_json.clear();
        out.message =
            "the importer took longer than " + timeout_words(bounds) + " and was killed (signal 9)";
        return;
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
        return;
    }
    const int exit_status = WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : -1;
    if (exit_status == 0) {
        out.result = model_import_outcome::kind::imported;
        return;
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
}

} // namespace

bool address_space_bound_applies() {
    return address_limit_possible;
}

model_import_outcome run_model_import(const model_import_bounds& bounds, std::string_view format,
                                      std::string_view model) {
    model_import_outcome out;
    const auto deadline = std::chrono::steady_clock::now() + bounds.timeout;
    importer_channels channels;
    if (auto why = open_channels(channels)) {
        out.message = std::move(*why);
        return out;
    }
    std::vector<std::string> arguments{bounds.program, "--format", std::string(format),
                                       "--max-face-vertices",
                                       std::to_string(bounds.max_face_vertices)};
    std::vector<char*> argv;
    const child_plan plan = plan_child(bounds, channels, arguments, argv);
    const pid_t child = ::fork();
    if (child < 0) {
        out.message = std::string("cannot start the importer: ") + std::strerror(errno);
        return out;
    }
    if (child == 0) {
        become_importer(plan);
    }
    channels.close_child_ends();
    if (const int exec_error = exec_error_of(channels.status_parent); exec_error != 0) {
        int ignored = 0;
        while (::waitpid(child, &ignored, 0) < 0 && errno == EINTR) {
        }
        out.message =
            "the importer " + bounds.program + " could not be run: " + std::strerror(exec_error);
        return out;
    }
    exchange_end end = exchange_with_importer(channels, model, bounds, deadline, out.mesh_json);
    if (!end.wait_error.empty()) {
        out.message = end.wait_error;
    }
    const int wait_status = reap(child, deadline, end);
    judge(bounds, end, wait_status, out);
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
