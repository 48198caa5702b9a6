# One GoogleTest executable per module test file (tests/<module>_test.cc), discovered by CTest.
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
  if(test_name MATCHES "^server_")
    target_link_libraries(${test_name} PRIVATE wxroute_server_lib)
  endif()
  if(test_name STREQUAL "cli_test")
    add_dependencies(${test_name} wxroute wxroute-server)  # it runs both binaries
  endif()
  gtest_discover_tests(${test_name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endforeach()
