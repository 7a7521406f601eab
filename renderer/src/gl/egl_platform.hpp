#pragma once

// The thin EGL platform layer under gl_context (Filament's PlatformEGLHeadless is the model):
// error names, extension strings parsed once, EGL device enumeration, and a process-wide
// reference count of initialized displays. Private to renderer/: it includes <EGL/egl.h>.

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace halfway::renderer::egl {

// "EGL_BAD_MATCH", or "EGL error 0x1234" for a code this header does not know.
std::string error_name(EGLint code);

// error_name(eglGetError()): call right after the failing EGL call, on the same thread (the
// error is per thread and the next EGL call resets it).
std::string last_error();

// Whether the space-separated extension list contains exactly `name` (not a prefix of a
// longer name: EGL_KHR_image is not EGL_KHR_image_base). A null list contains nothing.
bool has_extension(const char* list, std::string_view name);

// The client extensions (eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS)), read once per
// process; they cannot change while it runs.
struct client_extensions {
    bool device_enumeration = false;   // EGL_EXT_device_enumeration
    bool device_query = false;         // EGL_EXT_device_query
    bool platform_device = false;      // EGL_EXT_platform_device
    bool platform_surfaceless = false; // EGL_MESA_platform_surfaceless
};
const client_extensions& client();

// One EGL device as eglQueryDevicesEXT lists it (glvnd merges the lists of every vendor).
struct device {
    EGLDeviceEXT handle = EGL_NO_DEVICE_EXT;
    std::size_t index = 0;
    std::size_t count = 0;
    std::string extensions; // eglQueryDeviceStringEXT(EGL_EXTENSIONS)
    std::string drm_node;   // render node if known, else primary node, else empty
    std::string drm_primary_node;
    std::string drm_render_node;
    bool software = false; // EGL_MESA_device_software
    // Has EGL_EXT_device_drm or EGL_EXT_device_drm_render_node and is not software. (Mesa
    // 22.3.6 lists EGL_EXT_device_drm_render_node on its software device too, with no node.)
    bool hardware = false;

    // "EGL device 1 of 2: /dev/dri/renderD128 (EGL_EXT_device_drm EGL_EXT_device_drm_...)"
    std::string description() const;
};

// Every EGL device, or the reason there are none to enumerate.
struct device_list {
    std::vector<device> devices;
    std::optional<std::string> unavailable; // set when enumeration itself is not possible
};
device_list enumerate_devices();

// The device an initialized display was opened on (EGL_EXT_device_query), described as in
// device::description(); empty when the display cannot say.
std::string display_device_description(EGLDisplay display);

// The display extensions a context needs, parsed once per initialization.
struct display_extensions {
    bool create_context = false;            // EGL_KHR_create_context (core in EGL 1.5)
    bool create_context_robustness = false; // EGL_EXT_create_context_robustness
    bool no_config_context = false;         // EGL_KHR_no_config_context
    bool surfaceless_context = false;       // EGL_KHR_surfaceless_context
    bool opengl_api = false;                // "OpenGL" in EGL_CLIENT_APIS
};

// A reference to an initialized EGLDisplay. EGL returns the same EGLDisplay for the same
// platform and native display everywhere in a process, and one eglTerminate ends it for every
// user, so two gl_contexts on one display must not terminate it under each other
// (EGL_KHR_display_reference, which would count for us, is not in Mesa 22.3.6).
//
// The first reference calls eglInitialize, under one process-wide mutex. No reference calls
// eglTerminate, not even the last: the display stays initialized until the process exits
// (Mesa's libEGL finalizes its displays in its own atexit handler). Why, on Mesa 22.3.6:
// eglTerminate dlcloses the DRI driver (swrast_dri.so, LLVM included), so the next context
// would reload it and JIT again, and memory that the driver keeps in its static data (112 bytes
// after transform feedback on llvmpipe) is lost at each unload. LeakSanitizer reports those
// blocks, and no suppression can name the driver: by the time it reports, the library is
// unmapped and its frames are misattributed to the executable. The counts stay for tests and
// diagnostics. Move-only.
class display_ref {
public:
    display_ref() = default;
    // Initializes the display if this process has not yet, and takes a reference to it. On
    // failure returns an empty ref and sets `error` to the EGL error name.
    static display_ref acquire(EGLDisplay display, std::string& error);
    ~display_ref();
    display_ref(display_ref&& other) noexcept;
    display_ref& operator=(display_ref&& other) noexcept;
    display_ref(const display_ref&) = delete;
    display_ref& operator=(const display_ref&) = delete;

    EGLDisplay get() const noexcept { return display_; }
    explicit operator bool() const noexcept { return display_ != EGL_NO_DISPLAY; }
    EGLint major() const noexcept { return major_; }
    EGLint minor() const noexcept { return minor_; }
    const display_extensions& extensions() const noexcept { return extensions_; }
    // The display's EGL_EXTENSIONS string, for reporting.
    const std::string& extension_string() const noexcept { return extension_string_; }

    void reset() noexcept;

private:
    EGLDisplay display_ = EGL_NO_DISPLAY;
    EGLint major_ = 0;
    EGLint minor_ = 0;
    display_extensions extensions_;
    std::string extension_string_;
};

// How many display_refs hold `display` now (0 when none, initialized or not): for tests.
std::size_t display_reference_count(EGLDisplay display);

} // namespace halfway::renderer::egl
