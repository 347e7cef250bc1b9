# worker/: the two worker binaries and what they run. serve/ (the loop both share: gRPC, no
# GL), bake/ (EGL + GL hemicubes), trace/ (the octree ray tracer on CPU threads). Task
# handlers live in libraries so tests can run them without a server.

rad_library(rad_worker_serve SOURCES serve/worker_loop.cc serve/worker_session.cc serve/drain.cc serve/serve_cli.cc
  DEPS rad_rpc rad_scene spdlog::spdlog CLI11::CLI11)

# The image stage: tracer (camera, shading, tiles), the local render pipeline, the tile task.
rad_library(rad_tracer SOURCES trace/tracer.cc trace/local_trace.cc
  DEPS rad_trace_core rad_bake_core spdlog::spdlog Threads::Threads)
rad_library(rad_trace_task SOURCES trace/trace_task.cc DEPS rad_tracer rad_worker_serve rad_rpc_tasks)
rad_executable(rad-tracer SOURCES trace/main.cc DEPS rad_trace_task CLI11::CLI11)


if(RAD_BUILD_GL)
  # The GL side: EGL context, hemicube gatherer (with the punctual lights' shadow rays through
  # the octree of core/trace), the local bake, the gather task, rad-baker.
  rad_library(rad_bake SOURCES bake/egl_context.cc bake/gl_gatherer.cc bake/gl_gatherer_setup.cc
    bake/gl_capture.cc bake/baker.cc
    DEPS rad_bake_core rad_trace_core OpenGL::EGL OpenGL::OpenGL spdlog::spdlog)
  # The capture's per-pixel loop (BuildRow): -O3 as core/bake/transport.cc (same bits).
  set_source_files_properties(bake/gl_capture.cc PROPERTIES COMPILE_OPTIONS "-O3;-ffp-contract=off")
  rad_library(rad_bake_task SOURCES bake/bake_task.cc DEPS rad_bake rad_worker_serve rad_rpc_tasks)
  rad_executable(rad-baker SOURCES bake/main.cc DEPS rad_bake_task CLI11::CLI11)
endif()

# The serve loop's pure parts (no server, no GL).
rad_gtest(worker_tests LABELS service SOURCES serve/worker_loop_test.cc DEPS rad_worker_serve)
