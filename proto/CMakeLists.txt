# Generated protobuf and gRPC code for wxroute.v1: its own target, never included by core/.
add_library(wxroute_proto STATIC)
target_sources(wxroute_proto PRIVATE wxroute/v1/routing.proto)
target_link_libraries(wxroute_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(wxroute_proto PUBLIC "${CMAKE_CURRENT_BINARY_DIR}")
protobuf_generate(TARGET wxroute_proto LANGUAGE cpp
  IMPORT_DIRS "${CMAKE_CURRENT_SOURCE_DIR}"
  PROTOC_OUT_DIR "${CMAKE_CURRENT_BINARY_DIR}")
protobuf_generate(TARGET wxroute_proto LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=\$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
  IMPORT_DIRS "${CMAKE_CURRENT_SOURCE_DIR}"
  PROTOC_OUT_DIR "${CMAKE_CURRENT_BINARY_DIR}")
# Generated code is not ours to warn about.
target_compile_options(wxroute_proto PRIVATE -w)
