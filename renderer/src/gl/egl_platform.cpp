#include "gl/egl_platform.hpp"

#include <cstdio>
#include <map>
#include <mutex>
#include <utility>

namespace halfway::renderer::egl {

namespace {

// EGL_EXT_device_enumeration and EGL_EXT_device_query are extensions: their entry points come
// from eglGetProcAddress, never from the link line (glvnd's libEGL does not export them).
struct device_functions {
    PFNEGLQUERYDEVICESEXTPROC query_devices = nullptr;
    PFNEGLQUERYDEVICESTRINGEXTPROC query_device_string = nullptr;
    PFNEGLQUERYDISPLAYATTRIBEXTPROC query_display_attrib = nullptr;
};

const device_functions& functions() {
    static const device_functions loaded = [] {
        device_functions f;
        const auto& ext = client();
        if (ext.device_enumeration) {
            f.query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(
                eglGetProcAddress("eglQueryDevicesEXT"));
        }
        if (ext.device_query) {
            f.query_device_string = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(
                eglGetProcAddress("eglQueryDeviceStringEXT"));
            f.query_display_attrib = reinterpret_cast<PFNEGLQUERYDISPLAYATTRIBEXTPROC>(
                eglGetProcAddress("eglQueryDisplayAttribEXT"));
        }
        return f;
    }();
    return loaded;
}

std::string device_string(EGLDeviceEXT device, EGLint name) {
    const auto query = functions().query_device_string;
    if (query == nullptr) {
        return {};
    }
    const char* value = query(device, name);
    if (value == nullptr) {
        // A device without that string (the software device has no DRM node) sets
        // EGL_BAD_PARAMETER; clear it so it cannot be mistaken for a later call's error.
        (void)eglGetError();
        return {};
    }
    return value;
}

// The displays this process initialized, with the counts behind display_ref. Never destroyed:
// a gl_context that outlives static destruction (a detached thread at exit) must still find it.
struct registry {
    struct entry {
        std::size_t references = 0;
        bool initialized = false;
        EGLint major = 0;
        EGLint minor = 0;
    };
    std::mutex mutex;
    std::map<EGLDisplay, entry> displays;
};

registry& displays() {
    static auto* instance = new registry;
    return *instance;
}

display_extensions parse_display_extensions(EGLDisplay display, EGLint major, EGLint minor,
                                            std::string& extension_string) {
    const char* list = eglQueryString(display, EGL_EXTENSIONS);
    extension_string = list != nullptr ? list : "";
    const char* apis = eglQueryString(display, EGL_CLIENT_APIS);
    display_extensions ext;
    // EGL 1.5 made EGL_KHR_create_context core (the attributes keep their values).
    ext.create_context =
        has_extension(list, "EGL_KHR_create_context") || major > 1 || (major == 1 && minor >= 5);
    ext.create_context_robustness = has_extension(list, "EGL_EXT_create_context_robustness");
    ext.no_config_context = has_extension(list, "EGL_KHR_no_config_context");
    ext.surfaceless_context = has_extension(list, "EGL_KHR_surfaceless_context");
    ext.opengl_api = has_extension(apis, "OpenGL");
    return ext;
}

} // namespace

std::string error_name(EGLint code) {
    switch (code) {
    case EGL_SUCCESS:
        return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
        return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
        return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
        return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
        return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
        return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
        return "EGL_BAD_CONTEXT";
    case EGL_BAD_CURRENT_SURFACE:
        return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY:
        return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
        return "EGL_BAD_MATCH";
    case EGL_BAD_NATIVE_PIXMAP:
        return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW:
        return "EGL_BAD_NATIVE_WINDOW";
    case EGL_BAD_PARAMETER:
        return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE:
        return "EGL_BAD_SURFACE";
    case EGL_CONTEXT_LOST:
        return "EGL_CONTEXT_LOST";
    case EGL_BAD_DEVICE_EXT:
        return "EGL_BAD_DEVICE_EXT";
    default:
        break;
    }
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "EGL error 0x%04X", static_cast<unsigned>(code));
    return buffer;
}

std::string last_error() {
    return error_name(eglGetError());
}

bool has_extension(const char* list, std::string_view name) {
    if (list == nullptr || name.empty()) {
        return false;
    }
    std::string_view rest(list);
    while (!rest.empty()) {
        const auto space = rest.find(' ');
        const auto word = rest.substr(0, space);
        if (word == name) {
            return true;
        }
        if (space == std::string_view::npos) {
            break;
        }
        rest.remove_prefix(space + 1);
    }
    return false;
}

const client_extensions& client() {
    static const client_extensions parsed = [] {
        // Without EGL_EXT_client_extensions this returns null and sets EGL_BAD_DISPLAY:
        // then there are no client extensions, which is what the flags say.
        const char* list = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
        if (list == nullptr) {
            (void)eglGetError();
        }
        client_extensions ext;
        ext.device_enumeration = has_extension(list, "EGL_EXT_device_enumeration") ||
                                 has_extension(list, "EGL_EXT_device_base");
        ext.device_query = has_extension(list, "EGL_EXT_device_query") ||
                           has_extension(list, "EGL_EXT_device_base");
        ext.platform_device = has_extension(list, "EGL_EXT_platform_device");
        ext.platform_surfaceless = has_extension(list, "EGL_MESA_platform_surfaceless");
        return ext;
    }();
    return parsed;
}

std::string device::description() const {
    std::string text = "EGL device " + std::to_string(index) + " of " + std::to_string(count) +
                       ": " + (drm_node.empty() ? std::string("no DRM node") : drm_node);
    if (!extensions.empty()) {
        text += " (" + extensions + ")";
    }
    return text;
}

device_list enumerate_devices() {
    device_list list;
    const auto& ext = client();
    const auto& f = functions();
    if (!ext.device_enumeration || f.query_devices == nullptr) {
        list.unavailable = "no EGL_EXT_device_enumeration in the client extensions";
        return list;
    }
    if (!ext.platform_device) {
        list.unavailable = "no EGL_EXT_platform_device in the client extensions";
        return list;
    }
    EGLint count = 0;
    if (f.query_devices(0, nullptr, &count) != EGL_TRUE) {
        list.unavailable = "eglQueryDevicesEXT failed: " + last_error();
        return list;
    }
    std::vector<EGLDeviceEXT> handles(static_cast<std::size_t>(count > 0 ? count : 0));
    if (count > 0 && f.query_devices(count, handles.data(), &count) != EGL_TRUE) {
        list.unavailable = "eglQueryDevicesEXT failed: " + last_error();
        return list;
    }
    handles.resize(static_cast<std::size_t>(count > 0 ? count : 0));
    for (std::size_t i = 0; i < handles.size(); ++i) {
        device d;
        d.handle = handles[i];
        d.index = i;
        d.count = handles.size();
        d.extensions = device_string(d.handle, EGL_EXTENSIONS);
        const char* e = d.extensions.c_str();
        d.software = has_extension(e, "EGL_MESA_device_software");
        const bool drm = has_extension(e, "EGL_EXT_device_drm");
        const bool render_node = has_extension(e, "EGL_EXT_device_drm_render_node");
        d.hardware = (drm || render_node) && !d.software;
        if (drm) {
            d.drm_primary_node = device_string(d.handle, EGL_DRM_DEVICE_FILE_EXT);
        }
        if (render_node) {
            d.drm_render_node = device_string(d.handle, EGL_DRM_RENDER_NODE_FILE_EXT);
        }
        d.drm_node = !d.drm_render_node.empty() ? d.drm_render_node : d.drm_primary_node;
        list.devices.push_back(std::move(d));
    }
    return list;
}

std::string display_device_description(EGLDisplay display) {
    const auto& f = functions();
    if (f.query_display_attrib == nullptr) {
        return {};
    }
    EGLAttrib value = 0;
    if (f.query_display_attrib(display, EGL_DEVICE_EXT, &value) != EGL_TRUE || value == 0) {
        (void)eglGetError();
        return {};
    }
    const auto handle = reinterpret_cast<EGLDeviceEXT>(value);
    for (const auto& d : enumerate_devices().devices) {
        if (d.handle == handle) {
            return d.description();
        }
    }
    return {};
}

display_ref display_ref::acquire(EGLDisplay display, std::string& error) {
    display_ref ref;
    if (display == EGL_NO_DISPLAY) {
        error = "no display";
        return ref;
    }
    auto& r = displays();
    const std::lock_guard lock(r.mutex);
    auto& entry = r.displays[display];
    if (!entry.initialized) {
        EGLint major = 0;
        EGLint minor = 0;
        if (eglInitialize(display, &major, &minor) != EGL_TRUE) {
            error = "eglInitialize failed: " + last_error();
            r.displays.erase(display);
            return ref;
        }
        entry.initialized = true;
        entry.major = major;
        entry.minor = minor;
    }
    ++entry.references;
    ref.display_ = display;
    ref.major_ = entry.major;
    ref.minor_ = entry.minor;
    ref.extensions_ =
        parse_display_extensions(display, entry.major, entry.minor, ref.extension_string_);
    return ref;
}

display_ref::~display_ref() {
    reset();
}

display_ref::display_ref(display_ref&& other) noexcept
    : display_(std::exchange(other.display_, EGL_NO_DISPLAY)), major_(other.major_),
      minor_(other.minor_), extensions_(other.extensions_),
      extension_string_(std::move(other.extension_string_)) {}

display_ref& display_ref::operator=(display_ref&& other) noexcept {
    if (this != &other) {
        reset();
        display_ = std::exchange(other.display_, EGL_NO_DISPLAY);
        major_ = other.major_;
        minor_ = other.minor_;
        extensions_ = other.extensions_;
        extension_string_ = std::move(other.extension_string_);
    }
    return *this;
}

void display_ref::reset() noexcept {
    if (display_ == EGL_NO_DISPLAY) {
        return;
    }
    auto& r = displays();
    const std::lock_guard lock(r.mutex);
    const auto it = r.displays.find(display_);
    if (it != r.displays.end() && it->second.references > 0) {
        // At zero the display stays initialized for the next gl_context (see the header).
        --it->second.references;
    }
    display_ = EGL_NO_DISPLAY;
}

std::size_t display_reference_count(EGLDisplay display) {
    auto& r = displays();
    const std::lock_guard lock(r.mutex);
    const auto it = r.displays.find(display);
    return it == r.displays.end() ? 0 : it->second.references;
}

} // namespace halfway::renderer::egl
