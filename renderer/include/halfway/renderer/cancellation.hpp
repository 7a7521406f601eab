#pragma once

// The renderer's cancellation hook. The renderer does not know who may want a render stopped
// (a deadline, a client that went away): it asks a predicate at bounded-work boundaries, while
// it builds geometry and between the batches it draws a large mesh in.

#include <cstddef>
#include <functional>

namespace halfway::renderer {

// True: stop now. Called on the rendering thread, often (about every 64k triangles or vertices
// of work), so it must be cheap; it must not throw.
using stop_predicate = std::function<bool()>;

// Thrown by the CPU geometry stages (build_mesh and the primitive builders) when their
// predicate says stop. scene_renderer::render turns it into render_result::stopped and never
// lets it out; other callers of the builders see it only if they pass a predicate.
struct render_stopped {};

// Asks a predicate once every `stride` steps of work, so that asking costs nothing next to the
// work between two questions. An empty predicate is never asked.
class stop_poll {
public:
    // How many vertices or triangles of building work go between two questions: well under a
    // millisecond of it.
    static constexpr std::size_t default_stride = 65536;

    explicit stop_poll(const stop_predicate& should_stop, std::size_t stride = default_stride)
        : should_stop_(should_stop ? &should_stop : nullptr), stride_(stride) {}

    // `steps` units of work are done; throws render_stopped when a question is due and the
    // answer is stop.
    void step(std::size_t steps = 1) {
        if (should_stop_ == nullptr) {
            return;
        }
        since_question_ += steps;
        if (since_question_ >= stride_) {
            since_question_ = 0;
            check();
        }
    }
    // Asks now.
    void check() const {
        if (should_stop_ != nullptr && (*should_stop_)()) {
            throw render_stopped{};
        }
    }

private:
    const stop_predicate* should_stop_;
    std::size_t stride_;
    std::size_t since_question_ = 0;
};

} // namespace halfway::renderer
