# server/: rad-server. The RPC services over a RenderService facade; its parts: the job store
# (SQLite), the blob service over cas/, the worker registry, the planner (one file per stage,
# planner/), live progress, metrics, retention. No GL; never includes worker/.
rad_library(rad_server
  SOURCES blob_service.cc job_store.cc job_progress.cc worker_registry.cc metrics.cc retention.cc
          stream_watchdog.cc
          render_service.cc grpc_services.cc
          planner/planner.cc planner/planner_state.cc planner/task_group.cc planner/analyse.cc
          planner/bake_stage.cc planner/transport_holders.cc planner/trace_stage.cc planner/write_stage.cc
  DEPS rad_rpc rad_rpc_tasks rad_bake_core rad_trace_core SQLite::SQLite3
       gRPC::grpc++_reflection spdlog::spdlog)

add_subdirectory(web)

rad_executable(rad-server SOURCES main.cc DEPS rad_server rad_web CLI11::CLI11)

# The service side (no GL): blob store and BlobService over loopback gRPC, the job store, the
# RenderService with in-process workers. Also under ASan/UBSan.
rad_gtest(service_tests LABELS service TIMEOUT 300
  SOURCES blob_service_test.cc job_store_test.cc render_service_test.cc worker_limits_test.cc
  DEPS rad_server rad_web rad_testing_service)
