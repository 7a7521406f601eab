# renderer: everything between a validated scene and image bytes. So far the CPU geometry
# (primitives, explicit meshes, normals, camera and normal matrices), which needs no GL.
add_library(halfway_renderer
    src/camera_matrices.cpp
    src/mesh_builder.cpp
    src/newell.cpp
    src/normal_matrix.cpp
    src/primitives.cpp
    src/triangulate.cpp
)
add_library(halfway::renderer ALIAS halfway_renderer)
target_include_directories(halfway_renderer PUBLIC include PRIVATE src)
target_link_libraries(halfway_renderer PUBLIC halfway::protocol)
halfway_target_defaults(halfway_renderer)
