# The API layer: every conversion between the wire (wxroute.v1 messages and their JSON) and the
# core, request validation included. The server and the CLI both use it; it has no network,
# database or HTTP code of its own.
add_library(wxroute_api STATIC study_convert.cc)
target_include_directories(wxroute_api PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(wxroute_api PUBLIC wxroute::core wxroute_proto)
