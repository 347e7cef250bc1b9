if(RAD_BUILD_GL)
# The GL side: EGL context, hemicube gatherer, the bake pipeline and rad-baker.
add_library(rad_bake STATIC bake/egl_context.cc bake/gl_gatherer.cc bake/baker.cc)
target_include_directories(rad_bake PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(rad_bake PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad_bake PUBLIC rad_core OpenGL::EGL OpenGL::OpenGL spdlog::spdlog)

add_executable(rad-baker bake/main.cc)
target_compile_options(rad-baker PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad-baker PRIVATE rad_bake CLI11::CLI11)
endif()

# The CPU side of the image stage: octree ray tracer over the baked lightmaps, rad-tracer.
add_library(rad_trace STATIC trace/tracer.cc trace/render.cc)
target_include_directories(rad_trace PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(rad_trace PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad_trace PUBLIC rad_core spdlog::spdlog Threads::Threads)

add_executable(rad-tracer trace/main.cc)
target_compile_options(rad-tracer PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad-tracer PRIVATE rad_trace CLI11::CLI11)
