rad_executable(rad-bench SOURCES rad_bench.cc cornell_reference.cc transport_bench.cc trace_sweep.cc
  trace_vs_embree.cc dispatch_bench.cc scale_bench.cc
  DEPS rad_bake rad_tracer rad_server rad_testing rad_testing_service embree CLI11::CLI11)
target_compile_definitions(rad-bench PRIVATE RAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
