if(RAD_BUILD_GL)
# The GL side: EGL context, hemicube gatherer, the bake pipeline and rad-baker.
add_library(rad_bake STATIC bake/egl_context.cc bake/gl_gatherer.cc bake/baker.cc)
target_include_directories(rad_bake PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(rad_bake PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad_bake PUBLIC rad_core OpenGL::EGL OpenGL::OpenGL spdlog::spdlog)

add_executable(rad-baker bake/main.cc bake/bake_task.cc)
target_compile_options(rad-baker PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad-baker PRIVATE rad_bake rad_worker_serve CLI11::CLI11)
endif()

# The CPU side of the image stage: octree ray tracer over the baked lightmaps, rad-tracer.
add_library(rad_trace STATIC trace/tracer.cc trace/render.cc)
target_include_directories(rad_trace PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(rad_trace PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad_trace PUBLIC rad_core spdlog::spdlog Threads::Threads)

# The serve mode shared by both workers (gRPC, no GL); the handlers live with their worker.
add_library(rad_worker_serve STATIC serve/worker_loop.cc serve/serve_cli.cc)
target_include_directories(rad_worker_serve PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(rad_worker_serve PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad_worker_serve PUBLIC rad_convert rad_core spdlog::spdlog CLI11::CLI11)

add_executable(rad-tracer trace/main.cc trace/trace_task.cc)
target_compile_options(rad-tracer PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad-tracer PRIVATE rad_trace rad_worker_serve CLI11::CLI11)
