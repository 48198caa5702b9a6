# The `wxroute` command-line client.

# Forecast download (`wxroute weather fetch`, docs/forecast-download.md): inventories, HTTP Range
# requests through libcurl, datasets written atomically. Outside core/, which has no HTTP.
find_package(CURL REQUIRED)
add_library(wxroute_fetch STATIC fetch/inventory.cc fetch/http.cc fetch/fetcher.cc
                                 fetch/subset.cc)
target_include_directories(wxroute_fetch PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(wxroute_fetch PUBLIC wxroute::core CURL::libcurl nlohmann_json::nlohmann_json
                                     PRIVATE eccodes)

add_library(wxroute_cli STATIC
  cli_common.cc
  route_command.cc
  gci_command.cc
  polar_command.cc
  weather_command.cc
  route_output.cc
  ensemble_output.cc
  runs_command.cc
  study_command.cc
  study_remote.cc
  server_client.cc)
target_include_directories(wxroute_cli PUBLIC "${PROJECT_SOURCE_DIR}")
# The study store (store/) and the wire conversions (api/) are shared with the server; the CLI
# links nothing of server/.
target_link_libraries(wxroute_cli PUBLIC wxroute::core wxroute_proto wxroute_api wxroute_store
                                          gRPC::grpc++
                                          nlohmann_json::nlohmann_json CLI11::CLI11
                                          wxroute_fetch)

add_executable(wxroute wxroute_main.cc)
target_link_libraries(wxroute PRIVATE wxroute_cli)
