# Fuzz targets. Each is one LLVMFuzzerTestOneInput source with a committed corpus in
# corpus/<name>/ (and a dictionary where one helps):
#   - every build makes fuzz_<name>_replay, which runs the target over its corpus (and any
#     extra seed folders) without libFuzzer, as the CTest test fuzz_<name> (tier unit), so an
#     input that once crashed stays fixed;
#   - a HALFWAY_FUZZ build (clang-14) makes fuzz_<name>, the libFuzzer binary with ASan and
#     UBSan, which tests/fuzz/fuzz.sh runs for a bounded time.

# The replays are part of the unit tier.
set(halfway_test_tier unit)
set(halfway_fuzz_dir "${CMAKE_CURRENT_SOURCE_DIR}")
add_custom_target(halfway_fuzzers)

# halfway_add_fuzzer(name SOURCES ... LIBS ... [SEEDS dir...])
function(halfway_add_fuzzer name)
    cmake_parse_arguments(arg "" "" "SOURCES;LIBS;SEEDS" ${ARGN})
    set(corpus "${halfway_fuzz_dir}/corpus/${name}")
    add_executable(fuzz_${name}_replay ${arg_SOURCES} ${halfway_fuzz_dir}/replay_main.cpp)
    target_link_libraries(fuzz_${name}_replay PRIVATE ${arg_LIBS})
    target_include_directories(fuzz_${name}_replay PRIVATE ${halfway_fuzz_dir})
    halfway_target_defaults(fuzz_${name}_replay)
    add_test(NAME fuzz_${name} COMMAND fuzz_${name}_replay ${corpus} ${arg_SEEDS})
    set_tests_properties(fuzz_${name} PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 300)
    add_dependencies(halfway_unit_tests fuzz_${name}_replay)
    if(HALFWAY_FUZZ)
        add_executable(fuzz_${name} ${arg_SOURCES})
        target_link_libraries(fuzz_${name} PRIVATE ${arg_LIBS})
        target_include_directories(fuzz_${name} PRIVATE ${halfway_fuzz_dir})
        halfway_target_defaults(fuzz_${name})
        target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
        add_dependencies(halfway_fuzzers fuzz_${name})
    endif()
endfunction()

halfway_add_fuzzer(parse_scene SOURCES parse_scene_fuzzer.cpp LIBS halfway::protocol
                   SEEDS ${PROJECT_SOURCE_DIR}/tests/data/scenes)

# `halfway import`'s model reading (tools/import/, Assimp), in process.
halfway_add_fuzzer(model_import SOURCES model_import_fuzzer.cpp LIBS halfway_import
                                                                    halfway::protocol)

halfway_add_fuzzer(mesh_spans SOURCES mesh_spans_fuzzer.cpp LIBS halfway::protocol)
target_include_directories(fuzz_mesh_spans_replay PRIVATE ${PROJECT_SOURCE_DIR}/protocol/src)
if(HALFWAY_FUZZ)
    target_include_directories(fuzz_mesh_spans PRIVATE ${PROJECT_SOURCE_DIR}/protocol/src)
endif()

# Just the header parsers' source, not halfway::server (no Beast, no Asio), and of the renderer
# only encode.cpp, for media_type() and format_name() (no GL), with the PNG, JPEG and WebP writers
# it calls (ZLIB::ZLIB is imported per directory; libdeflate's, libturbojpeg's and libwebp's
# targets are GLOBAL in renderer/).
find_package(ZLIB REQUIRED)
halfway_add_fuzzer(http_headers
                   SOURCES http_headers_fuzzer.cpp
                           ${PROJECT_SOURCE_DIR}/server/src/http/http_negotiation.cpp
                           ${PROJECT_SOURCE_DIR}/renderer/src/encoding/encode.cpp
                           ${PROJECT_SOURCE_DIR}/renderer/src/encoding/png_writer.cpp
                           ${PROJECT_SOURCE_DIR}/renderer/src/encoding/pixel_run_deflate.cpp
                           ${PROJECT_SOURCE_DIR}/renderer/src/encoding/lossy_writer.cpp
                   LIBS halfway::protocol PkgConfig::OpenImageIO PkgConfig::libdeflate ZLIB::ZLIB
                        PkgConfig::libturbojpeg PkgConfig::libwebp)
foreach(target fuzz_http_headers_replay fuzz_http_headers)
    if(TARGET ${target})
        target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/server/include
                                                     ${PROJECT_SOURCE_DIR}/renderer/include
                                                     ${PROJECT_SOURCE_DIR}/renderer/src)
    endif()
endforeach()

# A whole connection through the HTTP layer: bytes in, the transport over a local socket pair,
# the daemon's route table and handlers (no render worker), bytes out. Replayed in every build
# and fuzzed by fuzz.sh like the others.
halfway_add_fuzzer(http_session SOURCES http_session_fuzzer.cpp LIBS halfway::server)
