# The API layer: every conversion between the wire (wxroute.v1 messages and their JSON) and the
# core, request validation included, and the route and ensemble solves from request to answer
# over a DataResolver. The server and the CLI both use it; it has no network, database or HTTP
# code of its own.
add_library(wxroute_api STATIC ensemble_convert.cc json.cc route_api.cc route_convert.cc
                               study_convert.cc)
target_include_directories(wxroute_api PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(wxroute_api PUBLIC wxroute::core wxroute_proto
                                  PRIVATE nlohmann_json::nlohmann_json)
