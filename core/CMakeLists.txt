# The solver library: plain C++ in, plain C++ out. No gRPC, protobuf, HTTP or SQLite here.
# Each folder is one module; its sources are listed by folder so a new file needs no edit here.
set(WXROUTE_CORE_MODULES common geodesy grid polar weather land cost solver gci router study ensemble)
set(WXROUTE_CORE_SOURCES "")
foreach(module IN LISTS WXROUTE_CORE_MODULES)
  file(GLOB module_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cc")
  list(APPEND WXROUTE_CORE_SOURCES ${module_sources})
endforeach()

add_library(wxroute_core STATIC ${WXROUTE_CORE_SOURCES})
add_library(wxroute::core ALIAS wxroute_core)
target_include_directories(wxroute_core PUBLIC "${PROJECT_SOURCE_DIR}")
# No FMA contraction: the multi-versioned arc loops (core/cost/arc_cost.cc) must give the same bits
# on every CPU and agree with the scalar path that describes the waypoints. No errno from math
# functions and no trapping FP (the core reads neither), so selects and sqrt vectorise; neither
# changes a rounded result.
target_compile_options(wxroute_core PRIVATE -ffp-contract=off -fno-math-errno -fno-trapping-math)
target_compile_definitions(wxroute_core PUBLIC WXROUTE_VERSION="${PROJECT_VERSION}"
  PRIVATE WXROUTE_BUILT_IN_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
target_link_libraries(wxroute_core
  PUBLIC absl::status absl::statusor absl::strings absl::str_format absl::time
  PRIVATE Threads::Threads eccodes netCDF::netcdf PkgConfig::HDF5 OpenSSL::Crypto)
