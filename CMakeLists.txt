cmake_minimum_required(VERSION 3.25)
project(wxroute VERSION 0.1.0 LANGUAGES CXX)

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_BINARY_DIR)
  message(FATAL_ERROR "In-source builds are refused: use 'make' or 'cmake --preset release' "
                      "(build directory build/release). Remove CMakeCache.txt and CMakeFiles/ first.")
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(WXROUTE_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(WXROUTE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(WXROUTE_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(WXROUTE_FUZZ "Build the libFuzzer targets (clang; everything built with ASan/UBSan)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast
                    -Wcast-align -Wunused -Woverloaded-virtual
                    -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)
if(WXROUTE_WERROR)
  add_compile_options(-Werror)
endif()

find_package(absl CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(Threads REQUIRED)
find_package(eccodes CONFIG REQUIRED)
find_package(netCDF CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)
# The server and the CLI's gRPC client.
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5)  # netCDF-4 goes through HDF5 (NetcdfMutex)

if(WXROUTE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "WXROUTE_FUZZ needs clang++ (libFuzzer): configure with "
                        "-DCMAKE_CXX_COMPILER=clang++, as `make fuzz` does")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(api)
add_subdirectory(store)
add_subdirectory(server)
add_subdirectory(client)

if(WXROUTE_BUILD_TESTS)
  enable_testing()
  find_package(GTest CONFIG REQUIRED)
  add_subdirectory(tests)
endif()
if(WXROUTE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(WXROUTE_BUILD_BENCH)
  find_package(benchmark CONFIG REQUIRED)
  add_subdirectory(bench)
endif()
