# One GoogleTest executable per module test file (tests/<module>_test.cc), discovered by CTest.
# Labels (ctest -L LABEL): unit (one module in process), integration (real servers and CLI
# processes: server_*, cli_*), browser (web_browser), deploy (deploy_*). `make test` runs all of
# them, `make test-quick` the unit tests only.
include(GoogleTest)
file(GLOB WXROUTE_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc")
foreach(test_source IN LISTS WXROUTE_TEST_SOURCES)
  get_filename_component(test_name "${test_source}" NAME_WE)
  add_executable(${test_name} "${test_source}")
  target_link_libraries(${test_name} PRIVATE wxroute::core GTest::gtest GTest::gtest_main
                                             GTest::gmock nlohmann_json::nlohmann_json)
  target_compile_definitions(${test_name} PRIVATE
    WXROUTE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    WXROUTE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    WXROUTE_CLI_PATH="${PROJECT_BINARY_DIR}/client/wxroute")
  if(test_name MATCHES "^(server_|cli_ensemble|cli_api|fetch_server)")
    # cli_ensemble and cli_api start a server in process
    target_link_libraries(${test_name} PRIVATE wxroute_server_lib)
  endif()
  if(test_name MATCHES "^(store_|cli_study)")
    target_link_libraries(${test_name} PRIVATE wxroute_store)  # cli_study reads the stores
  endif()
  if(test_name MATCHES "^fetch_")
    # The download tests run the CLI against tests/fetch_server.py on loopback.
    target_link_libraries(${test_name} PRIVATE wxroute_fetch)
    add_dependencies(${test_name} wxroute wxroute-server)
    find_program(WXROUTE_PYTHON3 python3 REQUIRED)
    target_compile_definitions(${test_name} PRIVATE WXROUTE_PYTHON3="${WXROUTE_PYTHON3}"
      WXROUTE_FETCH_SERVER="${CMAKE_CURRENT_SOURCE_DIR}/fetch_server.py")
  endif()
  if(test_name STREQUAL "gfs_subset_test")
    # The load benchmark's input generator (bench/gfs_subset.h), checked against ecCodes' own
    # tools (grib_get, grib_get_data: Debian libeccodes-tools, installed by scripts/setup.sh).
    target_sources(${test_name} PRIVATE ${PROJECT_SOURCE_DIR}/bench/gfs_subset.cc)
    target_include_directories(${test_name} PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(${test_name} PRIVATE eccodes)
  endif()
  if(test_name MATCHES "^(cli_|server_postgres)")
    add_dependencies(${test_name} wxroute wxroute-server)  # they run the binaries
  endif()
  if(test_name MATCHES "^(server_|store_|cli_|fetch_cli|fetch_server)")
    set(test_label integration)  # store_: the PostgreSQL backend runs a real postgres
  else()
    set(test_label unit)
  endif()
  gtest_discover_tests(${test_name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS ${test_label})
endforeach()

# Deployment tests (deploy/)
# The nginx front end runs for real in front of the real server, the Kubernetes manifests
# validate offline, the Dockerfile is checked against the Makefile.
add_test(NAME deploy_nginx
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/deploy/nginx_test.sh $<TARGET_FILE:wxroute-server> $<TARGET_FILE:wxroute>
          # the browser test again, through nginx (WXROUTE_BASE_URL is the front end)
          ${CMAKE_CURRENT_SOURCE_DIR}/web/run_browser_test.sh $<TARGET_FILE:wxroute-server>)
add_test(NAME deploy_k8s_manifests
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/deploy/k8s_validate_test.sh ${CMAKE_CURRENT_BINARY_DIR}/deploy-npm
          $<TARGET_FILE:wxroute-server> $<TARGET_FILE:wxroute>)
add_test(NAME deploy_dockerfile
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/deploy/dockerfile_test.py $<TARGET_FILE:wxroute-server> $<TARGET_FILE:wxroute>)
set_tests_properties(deploy_nginx PROPERTIES TIMEOUT 420 LABELS deploy)
set_tests_properties(deploy_k8s_manifests PROPERTIES TIMEOUT 420 LABELS deploy)
set_tests_properties(deploy_dockerfile PROPERTIES TIMEOUT 120 LABELS deploy)
# The deployment for real (tests/deploy/podman_compose_test.sh: base images by debootstrap, the
# Dockerfile's images and a PostgreSQL image built with podman, deploy/compose.yaml run with
# podman-compose, a solve, a replica killed, the run read through the other) is run by
# `make test-podman`, not by `make test`: the packages it fetches are now fetched once and the
# host's compiler cache is mounted into the image build, but on a machine whose -dev packages
# are older than the archive's (as here) the image still compiles the server itself, which is
# most of a clean run (deploy/README.md has the figures).

# Browser tests (client/web)
# Headless Debian Chromium driven by playwright-core loads the page from wxroute-server
# --web-dir client/web/dist (or from WXROUTE_BASE_URL), solves Moorea -> Hiva Oa and checks what
# the page shows; `make test` builds the web first (`make web`).
add_test(NAME web_browser
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/web/run_browser_test.sh $<TARGET_FILE:wxroute-server>)
set_tests_properties(web_browser PROPERTIES TIMEOUT 300 LABELS browser)

# The REST API against its OpenAPI document (/v1/openapi.json): the real server's answers to every
# documented operation validated with Ajv (npm, tests/api/package-lock.json).
add_test(NAME api_openapi
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/api/run_openapi_test.sh ${CMAKE_CURRENT_BINARY_DIR}/api-npm
          $<TARGET_FILE:wxroute-server>)
set_tests_properties(api_openapi PROPERTIES TIMEOUT 300 LABELS integration)

# Independent reference solvers (tests/reference/, docs/reference-solvers.md): a library for tests
# and benchmarks that uses only core's polar (the vessel model), weather (the data access) and
# units, never the router's grid, cost, solver or router. Tests named reference_*_test link it.
add_library(wxroute_reference STATIC reference/zermelo.cc reference/isochrone_reference.cc
                                     reference/uniform_exact.cc)
target_link_libraries(wxroute_reference PUBLIC wxroute::core)
foreach(test_source IN LISTS WXROUTE_TEST_SOURCES)
  get_filename_component(test_name "${test_source}" NAME_WE)
  if(test_name MATCHES "^reference_")
    target_link_libraries(${test_name} PRIVATE wxroute_reference)
  endif()
endforeach()
# The ERA-Interim reference ladder (slow at fine settings: a program, not a test).
add_executable(reference_era_ladder reference/era_ladder_main.cc)
target_link_libraries(reference_era_ladder PRIVATE wxroute_reference)
target_compile_definitions(reference_era_ladder PRIVATE WXROUTE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
