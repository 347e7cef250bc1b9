# The thin client: rad (and the client calls the tests and benchmarks use). Links rad_rpc and
# the scene layer only: no solver, no tracer, no GL (tests/layering_test.sh checks the link).
rad_library(rad_client SOURCES client.cc DEPS rad_rpc rad_scene)
rad_executable(rad SOURCES main.cc DEPS rad_client CLI11::CLI11)
