# Benchmarks: outside ctest. Each drivers/bench/<name>.cpp is one program
# bench_<name>; scripts/bench.sh runs them.
find_package(benchmark CONFIG REQUIRED)
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(bench_${name} ${src})
  target_link_libraries(bench_${name} PRIVATE rve_parallel rve_io benchmark::benchmark
                        nlohmann_json::nlohmann_json CGAL::CGAL)
endforeach()
