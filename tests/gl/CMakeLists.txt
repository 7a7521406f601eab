# The gl tier: needs an EGL display and a desktop OpenGL 4.5 core context (Mesa llvmpipe in CI,
# HALFWAY_EGL_DEVICE picks another). The tests reach the private GL wrappers of renderer/src.
set(halfway_test_tier gl)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)

halfway_add_gtest(gl_context_test
    SOURCES
        egl_platform_test.cpp
        gl_check_test.cpp
        gl_context_test.cpp
        gl_handle_test.cpp
        gl_program_test.cpp
    LIBS halfway::renderer OpenGL::OpenGL OpenGL::EGL)
target_include_directories(gl_context_test PRIVATE "${PROJECT_SOURCE_DIR}/renderer/src")
target_compile_definitions(gl_context_test PRIVATE GL_GLEXT_PROTOTYPES=1)

# The renderer against the CPU double-precision reference of tests/support.
halfway_add_gtest(scene_renderer_test
    SOURCES scene_renderer_test.cpp
    LIBS halfway::renderer halfway_test_support PkgConfig::OpenImageIO)

# The daemon's readiness canary on the real renderer.
halfway_add_gtest(canary_render_test
    SOURCES canary_render_test.cpp
    LIBS halfway::server)

# Accuracy against the exact ray-cast ground truth, and the hard cases (docs/accuracy.md).
halfway_add_gtest(accuracy_test
    SOURCES accuracy_test.cpp
    LIBS halfway::renderer halfway_test_support)
