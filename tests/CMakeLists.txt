# One GoogleTest executable per tests/<folder>/<name>_test.cpp, linked against
# the library of the folder it mirrors. Shared helpers live in tests/common/.
find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

file(GLOB RVE_TEST_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/common/*.cpp)
add_library(rve_test_common STATIC ${RVE_TEST_COMMON_SOURCES})
target_include_directories(rve_test_common PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(rve_test_common PUBLIC rve_core GTest::gtest PRIVATE CGAL::CGAL)
target_compile_definitions(rve_test_common PUBLIC
  RVE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")

function(rve_add_tests folder)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cpp)
  foreach(src ${sources})
    get_filename_component(name ${src} NAME_WE)
    set(target ${folder}_${name})
    add_executable(${target} ${src})
    target_link_libraries(${target} PRIVATE rve_test_common GTest::gtest_main ${ARGN})
    target_compile_definitions(${target} PRIVATE
      RVE_CLI="$<TARGET_FILE:rverepair>")
    gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60
      PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
  endforeach()
endfunction()

rve_add_tests(core CGAL::CGAL)
rve_add_tests(io rve_io)
rve_add_tests(parallel rve_parallel CGAL::CGAL)
rve_add_tests(drivers rve_parallel rve_io nlohmann_json::nlohmann_json)
# The report's quality figures are tested as code, not through the CLI: the
# one drivers source they need is compiled into their test.
target_sources(drivers_quality_report_test PRIVATE ${CMAKE_SOURCE_DIR}/drivers/quality_report.cpp)
target_sources(drivers_allocator_test PRIVATE ${CMAKE_SOURCE_DIR}/drivers/allocator.cpp)
# The verification after the resolution, with the report helper it names
# nested pairs with.
target_sources(drivers_resolve_verify_test PRIVATE ${CMAKE_SOURCE_DIR}/drivers/resolve_verify.cpp
               ${CMAKE_SOURCE_DIR}/drivers/detect_report.cpp ${CMAKE_SOURCE_DIR}/drivers/cli_common.cpp)
target_link_libraries(drivers_resolve_verify_test PRIVATE spdlog::spdlog fmt::fmt)
# The signal handler of the CLI, in forked children.
target_sources(drivers_signal_test PRIVATE ${CMAKE_SOURCE_DIR}/drivers/cli_common.cpp)
target_link_libraries(drivers_signal_test PRIVATE spdlog::spdlog fmt::fmt)
# The checks before a large run (room on the disk, memory), with the CLI for
# the files they estimate.
target_sources(drivers_run_limits_test PRIVATE ${CMAKE_SOURCE_DIR}/drivers/cli_common.cpp)
target_link_libraries(drivers_run_limits_test PRIVATE spdlog::spdlog fmt::fmt)
# Strings the way other writers store them (h5py: variable length, UTF-8)
# are made with the HDF5 C API in the test itself.
target_include_directories(io_h5_store_test PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(io_h5_store_test PRIVATE ${HDF5_C_LIBRARIES})
