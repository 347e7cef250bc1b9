# Generated protobuf code, as its own library with SYSTEM includes so that
# warnings-as-errors does not apply to generated sources.
set(RAD_PROTOS ${CMAKE_CURRENT_SOURCE_DIR}/radiosity/v1/job_spec.proto)
set(RAD_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${RAD_PROTO_OUT})
set(RAD_PROTO_SRCS)
set(RAD_PROTO_HDRS)
foreach(proto ${RAD_PROTOS})
  get_filename_component(name ${proto} NAME_WE)
  list(APPEND RAD_PROTO_SRCS ${RAD_PROTO_OUT}/radiosity/v1/${name}.pb.cc)
  list(APPEND RAD_PROTO_HDRS ${RAD_PROTO_OUT}/radiosity/v1/${name}.pb.h)
endforeach()
add_custom_command(
  OUTPUT ${RAD_PROTO_SRCS} ${RAD_PROTO_HDRS}
  COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${RAD_PROTO_OUT} ${RAD_PROTOS}
  DEPENDS ${RAD_PROTOS}
  COMMENT "protoc radiosity/v1")
add_library(rad_proto STATIC ${RAD_PROTO_SRCS})
target_include_directories(rad_proto SYSTEM PUBLIC ${RAD_PROTO_OUT} ${Protobuf_INCLUDE_DIRS})
target_link_libraries(rad_proto PUBLIC protobuf::libprotobuf)

# Services (messages + gRPC stubs): their own library, so code that only needs the JobSpec
# (core, the workers' local modes) does not link gRPC.
set(RAD_GRPC_PROTOS ${CMAKE_CURRENT_SOURCE_DIR}/radiosity/v1/blob.proto
    ${CMAKE_CURRENT_SOURCE_DIR}/radiosity/v1/job.proto ${CMAKE_CURRENT_SOURCE_DIR}/radiosity/v1/worker.proto
    ${CMAKE_CURRENT_SOURCE_DIR}/radiosity/v1/planner_state.proto)
set(RAD_GRPC_SRCS)
foreach(proto ${RAD_GRPC_PROTOS})
  get_filename_component(name ${proto} NAME_WE)
  list(APPEND RAD_GRPC_SRCS ${RAD_PROTO_OUT}/radiosity/v1/${name}.pb.cc
       ${RAD_PROTO_OUT}/radiosity/v1/${name}.grpc.pb.cc)
endforeach()
add_custom_command(
  OUTPUT ${RAD_GRPC_SRCS}
  COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${RAD_PROTO_OUT}
          --grpc_out=${RAD_PROTO_OUT} --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
          ${RAD_GRPC_PROTOS}
  DEPENDS ${RAD_GRPC_PROTOS} ${RAD_PROTOS}
  COMMENT "protoc + grpc radiosity/v1 services")
add_library(rad_grpc_proto STATIC ${RAD_GRPC_SRCS})
target_include_directories(rad_grpc_proto SYSTEM PUBLIC ${RAD_PROTO_OUT} ${Protobuf_INCLUDE_DIRS})
target_link_libraries(rad_grpc_proto PUBLIC rad_proto protobuf::libprotobuf gRPC::grpc++)
