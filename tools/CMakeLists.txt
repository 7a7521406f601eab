# The offline command-line tool: `halfway validate` now, `halfway render` with the renderer.
add_executable(halfway halfway_main.cpp)
target_link_libraries(halfway PRIVATE halfway::protocol)
halfway_target_defaults(halfway)
