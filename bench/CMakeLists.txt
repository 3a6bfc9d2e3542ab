find_package(benchmark REQUIRED)
add_executable(bench_mesh bench_mesh.cpp)
target_link_libraries(bench_mesh PRIVATE cleftplate_core benchmark::benchmark)
