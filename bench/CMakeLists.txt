# Benchmarks (never run by `make test`): Google Benchmark for the inner loop, and an end-to-end
# program that prints the figures recorded in bench/RESULTS.md. `make bench` runs both.
add_executable(arc_kernel_bench arc_kernel_bench.cc)
target_link_libraries(arc_kernel_bench PRIVATE wxroute::core benchmark::benchmark)
target_compile_definitions(arc_kernel_bench PRIVATE WXROUTE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

add_executable(route_bench route_bench.cc)
target_link_libraries(route_bench PRIVATE wxroute::core)
target_compile_definitions(route_bench PRIVATE WXROUTE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

add_executable(data_bench data_bench.cc)
target_link_libraries(data_bench PRIVATE wxroute::core)
target_compile_definitions(data_bench PRIVATE WXROUTE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

add_executable(land_bench land_bench.cc)
target_link_libraries(land_bench PRIVATE wxroute::core)

add_executable(serve_bench serve_bench.cc)
target_link_libraries(serve_bench PRIVATE wxroute_server_lib)

# The error bar's coverage against the independent references (tests/reference).
if(TARGET wxroute_reference)
  add_executable(coverage_bench coverage_bench.cc)
  target_link_libraries(coverage_bench PRIVATE wxroute_reference)
  target_compile_definitions(coverage_bench PRIVATE WXROUTE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
endif()

# 31 ensemble members through core/ensemble (the issue's <= 2 s target with geometry cached).
add_executable(ensemble_bench ensemble_bench.cc)
target_link_libraries(ensemble_bench PRIVATE wxroute::core)
target_compile_definitions(ensemble_bench PRIVATE WXROUTE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

# Durable run-log inserts/s with concurrent writers, SQLite and PostgreSQL (a server started as
# the tests start it: tests/pg_fixture.h, which needs GoogleTest's TempDir).
add_executable(store_bench store_bench.cc)
target_link_libraries(store_bench PRIVATE wxroute_server_lib GTest::gtest)

# Harbour to harbour (issue 12): the pairs of tests/data/harbours and the open-ocean case.
add_executable(harbour_bench harbour_bench.cc)
target_link_libraries(harbour_bench PRIVATE wxroute::core)
target_compile_definitions(harbour_bench PRIVATE WXROUTE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                                 WXROUTE_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")

# Loading a 10-day 0.25 deg GFS subset over 40 x 30 deg (81 steps, wind) through the server's
# dataset cache (issue 13: <= 2 s, <= 500 MB resident, ecCodes start-up paid once per process).
# The input is built at bench time from a real GFS message (gfs_subset.h).
add_library(wxroute_gfs_subset STATIC gfs_subset.cc)
target_include_directories(wxroute_gfs_subset PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wxroute_gfs_subset PUBLIC wxroute::core PRIVATE eccodes)
add_executable(make_gfs_subset make_gfs_subset.cc)
target_link_libraries(make_gfs_subset PRIVATE wxroute_gfs_subset)
add_executable(forecast_load_bench forecast_load_bench.cc)
target_link_libraries(forecast_load_bench PRIVATE wxroute_gfs_subset wxroute_server_lib)
target_compile_definitions(forecast_load_bench PRIVATE WXROUTE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

# The first solve of a process (geometry built), one per process: the issue's cold case.
add_executable(cold_bench cold_bench.cc)
target_link_libraries(cold_bench PRIVATE wxroute::core)
target_compile_definitions(cold_bench PRIVATE WXROUTE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

# Nothing acknowledged lost in rounds of kill -9 under load, on each backend (issue 15): the real
# wxroute-server killed and restarted on the same SQLite file or PostgreSQL database (a server
# started as the tests start it: tests/pg_fixture.h).
add_executable(kill_bench kill_bench.cc)
target_link_libraries(kill_bench PRIVATE wxroute_server_lib GTest::gtest nlohmann_json::nlohmann_json)
add_dependencies(kill_bench wxroute-server)
target_compile_definitions(kill_bench PRIVATE WXROUTE_SERVER_PATH="$<TARGET_FILE:wxroute-server>"
                                              WXROUTE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
