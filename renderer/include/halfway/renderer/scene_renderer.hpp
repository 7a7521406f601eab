#pragma once

// Turns a validated scene into pixels with one GL context. No EGL or GL headers here.

#include <halfway/protocol/scene.hpp>
#include <halfway/renderer/gl_context.hpp>
#include <halfway/renderer/image.hpp>

#include <glm/glm.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace halfway::renderer {

struct render_options {
    // Float samples, unclamped colour (EXR); otherwise 8-bit samples, clamped as protocol
    // section 3 says.
    bool float_samples = false;
    // Whether the shader clamps colour as protocol section 3 says for 8-bit output; empty:
    // exactly when the samples are not float (the product's rule). Set it to read float
    // samples of what the 8-bit image would show before quantization (accuracy measurements).
    std::optional<bool> clamp_colour{};
};

struct render_timings {
    double render_ms = 0;   // geometry, upload, draw, up to glFinish
    double readback_ms = 0; // resolve, glReadPixels, row flip and sample conversion
};

struct render_result {
    std::optional<image> picture; // set on success
    std::string error;            // why not, on failure
    render_timings timings;
};

// Renders scenes with the gl_context it owns. Threading: like its context, a scene_renderer
// belongs to one thread; construct, use and destroy it there. What it keeps between jobs
// (compiled programs per shader variant, the framebuffer of the last image size) is only ever
// touched by that thread.
//
// Failures are values: render() reports them in render_result::error. After a failure that
// hit the context (out of memory, reset) usable() turns false for good and the owner must
// replace the renderer; other jobs never see the failed one's state.
class scene_renderer {
public:
    explicit scene_renderer(gl_context context);
    ~scene_renderer();
    scene_renderer(scene_renderer&&) noexcept;
    scene_renderer& operator=(scene_renderer&&) noexcept;

    render_result render(const protocol::scene& scene, const render_options& options = {});

    // The per-vertex colours (RGBA) of one object exactly as the vertex stage computes them in
    // vertex shading mode, captured with transform feedback, in the order of
    // build_mesh(object.shape)'s vertices. For tests against an independent reference.
    std::variant<std::vector<glm::vec4>, std::string>
    capture_vertex_colours(const protocol::scene& scene, std::size_t object_index,
                           const render_options& options = {});

    const backend_info& info() const;
    bool usable() const;
    // GL_MAX_SAMPLES of this context (4 on Mesa llvmpipe 22.3.6). A scene asking for more
    // samples still gets them: MSAA with this many, times horizontal supersampling.
    std::uint32_t max_samples() const;
    std::size_t cached_program_count() const;

private:
    struct impl;
    std::unique_ptr<impl> impl_;
};

} // namespace halfway::renderer
