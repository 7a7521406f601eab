# The offline command-line tool: `halfway validate`, `halfway render` and `halfway import`.
add_executable(halfway halfway_main.cpp)
# --server URL renders through a daemon with the client library of server/ (the only code that
# knows sockets); the daemon itself is not linked.
target_link_libraries(halfway PRIVATE halfway::protocol halfway::renderer halfway::http_client)
halfway_target_defaults(halfway)

# What EGL display and GL driver gl_context picks on this machine, as JSON (for GPU machines).
add_executable(halfway-egl-probe egl_probe.cpp)
target_link_libraries(halfway-egl-probe PRIVATE halfway::renderer nlohmann_json::nlohmann_json)
halfway_target_defaults(halfway-egl-probe)

# `halfway import`: model files through Assimp into scenes (docs/import.md). Its own library so
# that Assimp is on the link line of the targets that import and of no other.
find_package(assimp 5 REQUIRED)
add_library(halfway_import STATIC import/model_import.cpp import/isolated_import.cpp)
target_include_directories(halfway_import PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/import)
target_link_libraries(halfway_import PUBLIC nlohmann_json::nlohmann_json PRIVATE assimp::assimp
                                                                                glm::glm)
halfway_target_defaults(halfway_import)
target_link_libraries(halfway PRIVATE halfway_import)

# What halfwayd runs for each model body of POST /v1/meshes (docs/import.md, "As a mesh
# upload"): the model on stdin, one explicit mesh as JSON on stdout, under the resource bounds
# the daemon sets. Assimp and JSON only, so its address-space bound can be tight.
add_executable(halfway-import-worker import/import_worker_main.cpp)
target_link_libraries(halfway-import-worker PRIVATE halfway_import)
halfway_target_defaults(halfway-import-worker)
# halfwayd finds it next to itself or in ../tools/ (model_import_process.hpp): building the
# daemon builds its importer, so the build tree's daemon takes model bodies as the image's does.
add_dependencies(halfwayd halfway-import-worker)
