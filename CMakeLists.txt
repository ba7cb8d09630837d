cmake_minimum_required(VERSION 3.20)
project(rverepair VERSION 0.4.19 LANGUAGES C CXX)

# ---------------------------------------------------------------------------
# Build settings
# ---------------------------------------------------------------------------
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# Release is -O2 (the issue's choice), not CMake's default -O3.
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG" CACHE STRING "" FORCE)
set(CMAKE_C_FLAGS_RELEASE "-O2 -DNDEBUG" CACHE STRING "" FORCE)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(RVE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(RVE_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(RVE_SANITIZE "Build with ASan and UBSan" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

if(RVE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---------------------------------------------------------------------------
# Dependencies (Debian 12 packages, config packages where they exist)
# ---------------------------------------------------------------------------
find_package(Threads REQUIRED)
# Eigen must be found (config mode) before CGAL: CGAL's module path shadows it.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CGAL 5.5 REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(embree 3 CONFIG REQUIRED)
# Serial HDF5 on purpose: the MPI path gathers to one writer (see README,
# "MPI and HDF5"), so the parallel HDF5 build is not needed.
set(HDF5_PREFER_PARALLEL OFF)
find_package(HDF5 REQUIRED COMPONENTS C CXX HL)
find_package(MPI REQUIRED COMPONENTS CXX)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # SHA-256 of the inputs (io/sha256.cpp)
find_package(EXPAT REQUIRED)  # VTK XML input (io/vtk_xml.cpp)
find_package(ZLIB REQUIRED)   # its zlib-compressed data
find_package(LibLZMA REQUIRED)  # ... LZMA-compressed (xz streams)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)  # ... LZ4-compressed (no CMake package on Debian 12)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)
find_package(fmt CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)

set(RVE_WARNINGS -Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)

# ---------------------------------------------------------------------------
# Libraries: one target per folder. Only the folder's own dependencies are
# linked, so an include that breaks the direction core <- {parallel, io} <-
# drivers fails to compile or link.
# ---------------------------------------------------------------------------
file(GLOB RVE_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/core/*.cpp)
add_library(rve_core STATIC ${RVE_CORE_SOURCES})
target_include_directories(rve_core PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_options(rve_core PRIVATE ${RVE_WARNINGS})
target_compile_definitions(rve_core PUBLIC RVE_VERSION="${PROJECT_VERSION}")
target_link_libraries(rve_core PUBLIC Eigen3::Eigen PRIVATE CGAL::CGAL)
# core/inside.cpp converts to float in directed rounding modes (fesetround):
# its conversions must keep to the mode, so it says so itself instead of
# relying on CGAL's flags (GCC and Clang).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(core/inside.cpp PROPERTIES COMPILE_OPTIONS -frounding-math)
endif()

file(GLOB RVE_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/io/*.cpp)
add_library(rve_io STATIC ${RVE_IO_SOURCES})
target_compile_options(rve_io PRIVATE ${RVE_WARNINGS})
target_include_directories(rve_io PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(rve_io PRIVATE ${HDF5_DEFINITIONS})
target_link_libraries(rve_io PUBLIC rve_core PRIVATE ${HDF5_HL_LIBRARIES} ${HDF5_CXX_LIBRARIES} ${HDF5_C_LIBRARIES} OpenSSL::Crypto EXPAT::EXPAT ZLIB::ZLIB LibLZMA::LibLZMA PkgConfig::LZ4 TBB::tbb)

file(GLOB RVE_PARALLEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/parallel/*.cpp)
add_library(rve_parallel STATIC ${RVE_PARALLEL_SOURCES})
target_compile_options(rve_parallel PRIVATE ${RVE_WARNINGS})
target_link_libraries(rve_parallel PUBLIC rve_core TBB::tbb PRIVATE embree MPI::MPI_CXX)

# ---------------------------------------------------------------------------
# Drivers
# ---------------------------------------------------------------------------
file(GLOB RVE_DRIVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/drivers/*.cpp)
add_executable(rverepair ${RVE_DRIVER_SOURCES})
target_compile_options(rverepair PRIVATE ${RVE_WARNINGS})
target_link_libraries(rverepair PRIVATE rve_parallel rve_io nlohmann_json::nlohmann_json
                      spdlog::spdlog fmt::fmt MPI::MPI_CXX)
target_link_libraries(rverepair PRIVATE CLI11::CLI11)

# ---------------------------------------------------------------------------
# Tests and benchmarks
# ---------------------------------------------------------------------------
if(RVE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RVE_BUILD_BENCHMARKS)
  add_subdirectory(drivers/bench)
endif()
