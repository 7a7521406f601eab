# Benchmarks: built with the project, run by hand (bench/README.md); never timed in CI.
add_executable(bench_png_encode png_encode.cpp)
target_link_libraries(bench_png_encode PRIVATE halfway::renderer PkgConfig::OpenImageIO)
halfway_target_defaults(bench_png_encode)

# Speed against error over a sweep of tessellations, shading modes, models, samples, shininess
# and sizes, measured against the ray-cast ground truth of tests/support (docs/accuracy.md).
add_executable(bench_speed_vs_error speed_vs_error.cpp)
target_link_libraries(bench_speed_vs_error PRIVATE halfway::renderer halfway_test_support)
halfway_target_defaults(bench_speed_vs_error)

# The in-process bound of issue 6: parse, render, read back, encode per standard scene
# (docs/performance.md).
add_executable(bench_pipeline pipeline.cpp)
target_link_libraries(bench_pipeline PRIVATE halfway::renderer)
halfway_target_defaults(bench_pipeline)

# The Halfway-Error prediction alone (bench/predict.cpp), from the predictor's sources without
# GL or OpenImageIO, so that it runs under callgrind.
add_executable(bench_predict predict.cpp ${PROJECT_SOURCE_DIR}/renderer/src/prediction/auto_tessellation.cpp
                             ${PROJECT_SOURCE_DIR}/renderer/src/geometry/camera_matrices.cpp
                             ${PROJECT_SOURCE_DIR}/renderer/src/geometry/normal_matrix.cpp
                             ${PROJECT_SOURCE_DIR}/renderer/src/geometry/teapot.cpp)
target_include_directories(bench_predict PRIVATE ${PROJECT_SOURCE_DIR}/renderer/include
                                                 ${PROJECT_SOURCE_DIR}/renderer/src)
target_link_libraries(bench_predict PRIVATE halfway::protocol)
halfway_target_defaults(bench_predict)

# The end-to-end load generator of issue 6 (closed and open loop over keep-alive loopback);
# bench/load.py starts halfwayd and drives it (docs/performance.md). Sockets only: Beast, no GL.
find_package(Boost 1.81 REQUIRED)
find_package(Threads REQUIRED)
add_executable(bench_load load.cpp)
target_link_libraries(bench_load PRIVATE Boost::headers Threads::Threads nlohmann_json::nlohmann_json)
halfway_target_defaults(bench_load)

# Issue 6: parallel horizontal bands deflated into one zlib stream against the product's PNG
# encoder, idle and under load (bench/png_bands.cpp).
find_package(ZLIB REQUIRED)
add_executable(bench_png_bands png_bands.cpp)
target_link_libraries(bench_png_bands PRIVATE halfway::renderer PkgConfig::OpenImageIO ZLIB::ZLIB)
halfway_target_defaults(bench_png_bands)

# Issue 11: fits the render cost model (renderer/prediction/render_cost.hpp) to measured renders and prints
# its error (docs/performance.md, "Render cost model").
add_executable(bench_cost_fit cost_fit.cpp)
target_link_libraries(bench_cost_fit PRIVATE halfway::renderer)
halfway_target_defaults(bench_cost_fit)

# Issue 16: PNG encoder candidates (engine, level, zlib strategy, row filter) against the encoder
# of commit 89b3fb5, each checked to decode to the source pixels (docs/performance.md).
add_executable(bench_png_encoders png_encoders.cpp)
target_include_directories(bench_png_encoders PRIVATE ${PROJECT_SOURCE_DIR}/renderer/src)
target_link_libraries(bench_png_encoders PRIVATE halfway::renderer PkgConfig::OpenImageIO
                                                 ZLIB::ZLIB)
halfway_target_defaults(bench_png_encoders)
