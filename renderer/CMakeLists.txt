# renderer: everything between a validated scene and image bytes: the CPU geometry
# (primitives, explicit meshes, normals, camera and normal matrices), which needs no GL, and the
# headless EGL context with the GL object wrappers.
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
# pkg-config rather than OpenImageIOConfig.cmake: Debian 12's libopenimageio-dev 2.4.7 ships a
# CMake config whose targets reference /usr/bin/iconvert (package openimageio-tools) and a
# PyImath library, so find_package fails unless unrelated packages are installed.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OpenImageIO REQUIRED IMPORTED_TARGET GLOBAL OpenImageIO)
# The PNG writer (src/encoding/png_writer.cpp): libdeflate deflates, zlib is the measured alternative.
pkg_check_modules(libdeflate REQUIRED IMPORTED_TARGET GLOBAL libdeflate)
# JPEG and WebP (src/encoding/lossy_writer.cpp): called directly, faster than through OpenImageIO.
pkg_check_modules(libturbojpeg REQUIRED IMPORTED_TARGET GLOBAL libturbojpeg)
pkg_check_modules(libwebp REQUIRED IMPORTED_TARGET GLOBAL libwebp)
find_package(ZLIB REQUIRED)

add_library(halfway_renderer
    src/encoding/encode.cpp
    src/encoding/lossy_writer.cpp
    src/encoding/pixel_run_deflate.cpp
    src/encoding/png_writer.cpp
    src/geometry/camera_matrices.cpp
    src/geometry/draw_rules.cpp
    src/geometry/mesh_builder.cpp
    src/geometry/newell.cpp
    src/geometry/normal_matrix.cpp
    src/geometry/primitives.cpp
    src/geometry/teapot.cpp
    src/geometry/triangulate.cpp
    src/gl/egl_platform.cpp
    src/gl/gl_check.cpp
    src/gl/gl_context.cpp
    src/gl/gl_program.cpp
    src/gl/scene_renderer.cpp
    src/gl/shader_variant.cpp
    src/prediction/auto_tessellation.cpp
    src/prediction/render_cost.cpp
)
add_library(halfway::renderer ALIAS halfway_renderer)
target_include_directories(halfway_renderer PUBLIC include PRIVATE src)
# GL and EGL stay PRIVATE: public headers include neither. libOpenGL (glvnd) exports every core
# GL function, so there is no loader library; GL_GLEXT_PROTOTYPES asks glcorearb.h for them.
target_link_libraries(halfway_renderer PUBLIC halfway::protocol
                                       PRIVATE OpenGL::OpenGL OpenGL::EGL PkgConfig::OpenImageIO
                                               PkgConfig::libdeflate ZLIB::ZLIB
                                               PkgConfig::libturbojpeg PkgConfig::libwebp)
target_compile_definitions(halfway_renderer PRIVATE GL_GLEXT_PROTOTYPES=1)
halfway_target_defaults(halfway_renderer)
# The GLSL lives in real files under shaders/ and is compiled into the library.
halfway_embed(TARGET halfway_renderer NAMESPACE halfway::renderer SYMBOL lighting_glsl
              FILE ../shaders/lighting.glsl)
halfway_embed(TARGET halfway_renderer NAMESPACE halfway::renderer SYMBOL scene_vert_glsl
              FILE ../shaders/scene.vert)
halfway_embed(TARGET halfway_renderer NAMESPACE halfway::renderer SYMBOL scene_frag_glsl
              FILE ../shaders/scene.frag)
