# Benchmarks: built with the project, run by hand (bench/README.md); never timed in CI.
add_executable(bench_png_encode png_encode.cpp)
target_link_libraries(bench_png_encode PRIVATE halfway::renderer PkgConfig::OpenImageIO)
halfway_target_defaults(bench_png_encode)
