# testing/: test-only helpers (scenes made in code, procedural meshes, the Embree oracle, the
# GL fixture). Linked by tests and benchmarks, never by a shipped binary.
rad_library(rad_testing SOURCES procedural.cc scale_scene.cc DEPS rad_scene)
# Closed-form scenes for the lights, sky and material tests (GL: built with the baker).
if(RAD_BUILD_GL)
  rad_library(rad_testing_scenes SOURCES light_scenes.cc DEPS rad_bake rad_tracer GTest::gtest)
endif()
# Noop jobs for the service's scheduling tests and the dispatch benchmark.
rad_library(rad_testing_service SOURCES noop_jobs.cc DEPS rad_server)
# A misbehaving worker (wrong build, wrong session, hung tasks) for tests/hardening_test.sh.
rad_executable(rad-test-worker SOURCES worker_probe.cc DEPS rad_rpc CLI11::CLI11)
