# The service side: the content-addressed blob store and its gRPC service, the durable
# job/task store (SQLite, WAL), the planner (RenderService), the RPC layer and rad-server.
# No GL here. rad_convert is the one place protobuf messages convert to core types; the
# workers and the client use it too.
add_library(rad_convert STATIC convert.cc auth.cc blob_store.cc blob_service.cc)
target_include_directories(rad_convert PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(rad_convert PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad_convert PUBLIC rad_grpc_proto rad_trace absl::status absl::statusor
  absl::strings OpenSSL::Crypto)

add_library(rad_server STATIC job_store.cc render_service.cc grpc_services.cc metrics_http.cc)
target_include_directories(rad_server PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(rad_server PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad_server PUBLIC rad_convert rad_core rad_trace SQLite::SQLite3
  gRPC::grpc++_reflection spdlog::spdlog)

add_executable(rad-server main.cc)
target_compile_options(rad-server PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad-server PRIVATE rad_server CLI11::CLI11)
