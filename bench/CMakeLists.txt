add_executable(rad-bench rad_bench.cc trace_vs_embree.cc dispatch_bench.cc)
target_compile_options(rad-bench PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad-bench PRIVATE rad_bake rad_trace rad_server embree CLI11::CLI11)
target_compile_definitions(rad-bench PRIVATE RAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
