# wxroute-server: gRPC and REST adapters over the core, caches, worker pool, run log (SQLite or
# PostgreSQL, through store/pg_conn.h) and the studies (their store is store/: wxroute_store).
# Every server/*.cc but main.cc goes into wxroute_server_lib, which the tests link too.
file(GLOB WXROUTE_SERVER_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
list(REMOVE_ITEM WXROUTE_SERVER_SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/main.cc")
add_library(wxroute_server_lib STATIC ${WXROUTE_SERVER_SOURCES})
target_include_directories(wxroute_server_lib PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(wxroute_server_lib
  PUBLIC wxroute::core wxroute_proto wxroute_api wxroute_store gRPC::grpc++ gRPC::grpc++_reflection SQLite::SQLite3
         spdlog::spdlog nlohmann_json::nlohmann_json PkgConfig::HTTPLIB Threads::Threads
         OpenSSL::Crypto wxroute_fetch)  # wxroute_fetch: the forecast refresh

target_compile_definitions(wxroute_server_lib
  PRIVATE WXROUTE_BUILT_IN_WEB_DIR="${PROJECT_SOURCE_DIR}/client/web/dist")

add_executable(wxroute-server main.cc)
target_link_libraries(wxroute-server PRIVATE wxroute_server_lib CLI11::CLI11)
