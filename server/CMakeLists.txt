# The service side (issue 4, in progress): the content-addressed blob store and its gRPC
# service, the durable job/task store (SQLite, WAL). No GL here.
add_library(rad_server STATIC blob_store.cc blob_service.cc job_store.cc)
target_include_directories(rad_server PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(rad_server PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad_server PUBLIC rad_grpc_proto absl::status absl::statusor absl::strings
  OpenSSL::Crypto SQLite::SQLite3)
