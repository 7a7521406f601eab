#pragma once

// Turns a validated scene into pixels with one GL context. No EGL or GL headers here.

#include <halfway/protocol/scene.hpp>
#include <halfway/renderer/cancellation.hpp>
#include <halfway/renderer/gl/gl_context.hpp>
#include <halfway/renderer/image.hpp>

#include <glm/glm.hpp>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace halfway::renderer {

struct render_options {
    // Float samples, unclamped colour (EXR); otherwise 8-bit samples, clamped as
    // docs/protocol.md section 3 says.
    bool float_samples = false;
    // Whether the shader clamps colour as docs/protocol.md section 3 says for 8-bit output; empty:
    // exactly when the samples are not float (the product's rule). Set it to read float
    // samples of what the 8-bit image would show before quantization (accuracy measurements).
    std::optional<bool> clamp_colour{};
    // Asked before each object's geometry is built, about every 64k vertices or triangles
    // while it is built, and before each draw batch; when it says stop, the render ends there
    // (render_result::stopped). Empty: the render always runs to its end.
    stop_predicate should_stop{};
    // With should_stop set, an object of more triangles than this is drawn in batches of this
    // many, and before each batch is drawn the one before the last has finished rasterising
    // (a fence), so that a stop is heard within about two batches of work however large the
    // mesh. llvmpipe defers rasterisation until a flush, so without that wait one draw call
    // could not be interrupted at all. Smaller objects, and every object when should_stop is
    // empty or this is 0, are drawn in one call.
    std::uint32_t draw_batch_triangles = default_draw_batch_triangles;
    // Cull the back faces of closed opaque primitives, and for a lone convex one skip the depth
    // buffer (renderer/geometry/draw_rules.hpp): far less work a frame, but a few silhouette
    // samples change, those where the depth-tested image shows a back face through its own
    // front face by rounding (docs/performance.md has both). Off, the pixels are exactly the
    // depth-tested ones that tests/integration/pixel_identity holds.
    bool cull_back_faces = false;
    // Every object drawn with the depth test on and no face culled, whatever the scene: the
    // reference that the work renderer/geometry/draw_rules.hpp leaves out is checked against; the
    // product never sets it.
    bool full_pipeline = false;
    // CPU work of the caller's to run while the frame rasterises: called once, on this thread,
    // after every draw is queued and flushed and before the wait for the frame, so that it
    // costs no wall time where the rasteriser (llvmpipe's threads, or a GPU) takes longer. Not
    // called when the render fails or stops before its draws are queued.
    std::function<void()> while_drawing{};

    // Large enough that a typical object is one call, small enough that a stop waits for at
    // most one batch; docs/daemon.md has the measured stop latency and cost.
    static constexpr std::uint32_t default_draw_batch_triangles = 16384;
};

struct render_timings {
    double render_ms = 0;   // geometry, upload, draw, up to glFinish
    double readback_ms = 0; // resolve, glReadPixels, row flip and sample conversion
};

struct render_result {
    std::optional<image> picture; // set on success
    std::string error;            // why not, on failure
    render_timings timings;
    // Objects whose geometry was found uploaded already (hits) or was built and uploaded for
    // this render (misses); scene_renderer's geometry cache.
    std::uint32_t geometry_hits = 0;
    std::uint32_t geometry_misses = 0;
    // The render ended early because render_options::should_stop said so: no picture, no
    // error, and the renderer is as usable as before (nothing half-built is cached).
    bool stopped = false;
    // Draw calls issued: one per object, or per batch of a batched object.
    std::uint32_t draw_batches = 0;
};

// Renders scenes with the gl_context it owns. Threading: like its context, a scene_renderer
// belongs to one thread; construct, use and destroy it there. What it keeps between jobs
// (compiled programs per shader variant, the framebuffer of the last image size, uploaded
// geometry) is only ever touched by that thread.
//
// The geometry cache: an object's mesh is built (triangulated, normals computed, re-centred,
// converted to floats) and uploaded once, and later renders of the same mesh — under any
// transform, material, light or camera — draw the buffers already there. The key is what the
// mesh's geometry depends on: a primitive's parameters, an explicit mesh's digest
// (explicit_mesh::digest; a mesh without one, i.e. not parsed through a mesh_cache, is built
// each time, since hashing it here would cost what the cache saves). Bounded by bytes
// (geometry_cache_bytes; 0 turns it off): each entry is charged its vertex and index buffers
// plus 256 bytes, the least recently used go first.
//
// Failures are values: render() reports them in render_result::error. After a failure that
// hit the context (out of memory, reset) usable() turns false for good and the owner must
// replace the renderer; other jobs never see the failed one's state.
class scene_renderer {
public:
    static constexpr std::uint64_t default_geometry_cache_bytes = std::uint64_t{128} << 20;

    explicit scene_renderer(gl_context context,
                            std::uint64_t geometry_cache_bytes = default_geometry_cache_bytes);
    ~scene_renderer();
    scene_renderer(scene_renderer&&) noexcept;
    scene_renderer& operator=(scene_renderer&&) noexcept;

    // A scene that still has "auto" slices or stacks is drawn with what choose_tessellation
    // picks (auto_tessellation.hpp), on a copy; callers that report the choice resolve it
    // first (resolve_auto_tessellation), which leaves nothing for render() to do.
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
    // Bytes the geometry cache charges now.
    std::uint64_t geometry_cache_bytes() const;

private:
    struct impl;
    std::unique_ptr<impl> impl_;
};

} // namespace halfway::renderer
