# Test support: code the tests share that is not the product. reference_lighting is an
# independent double-precision transcription of docs/protocol.md section 3 that the GPU renderer's
# colours are checked against; reference_raycast is the exact-geometry ground truth of the
# accuracy measurements, image_error its metrics; png_reference_decoder the decoder that PNG
# encoders are checked with. None of it may ever depend on renderer/'s code: it links no renderer
# library, and reads one renderer header, the teapot's patch data as typed in (constants only).
find_package(ZLIB REQUIRED)
add_library(halfway_test_support STATIC reference_lighting.cpp reference_raycast.cpp image_error.cpp
                                        png_reference_decoder.cpp)
target_include_directories(halfway_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                           PRIVATE ${PROJECT_SOURCE_DIR}/renderer/include)
target_link_libraries(halfway_test_support PUBLIC halfway::protocol PRIVATE ZLIB::ZLIB)
halfway_target_defaults(halfway_test_support)
