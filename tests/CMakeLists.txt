# Cross-process, accuracy and CLI tests (unit tests sit beside their code).

# The tracer's CPU tests (no GL; also under ASan/UBSan): the octree against brute force and
# Embree on procedural meshes (testing/), shading and tiles. Beside their code they would make
# core/ include testing/.
rad_gtest(trace_tests LABELS trace TIMEOUT 900
  SOURCES octree_test.cc octree_embree_test.cc ${PROJECT_SOURCE_DIR}/worker/trace/tracer_test.cc
  DEPS rad_tracer rad_testing embree)

# The gather's level-of-detail tree (no GL) on procedural meshes (testing/).
rad_gtest(gather_lod_test LABELS core SOURCES gather_lod_test.cc DEPS rad_bake_core rad_testing)
rad_gtest(gather_cull_test LABELS core SOURCES gather_cull_test.cc DEPS rad_bake_core rad_testing)

# The layering rule (docs/architecture.md): includes point down, the client links no GL and
# no tracer.
add_test(NAME layering COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/layering_test.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(layering PROPERTIES LABELS core TIMEOUT 60)

if(RAD_BUILD_GL)
# GL accuracy tests (Mesa llvmpipe through EGL; no GPU needed) and whole-process tests.
rad_gtest(gl_form_factor_test SOURCES gl_form_factor_test.cc DEPS rad_bake rad_testing LABELS gl TIMEOUT 900)
rad_gtest(gl_bake_test SOURCES gl_bake_test.cc DEPS rad_bake rad_testing LABELS gl TIMEOUT 900)
rad_gtest(gl_transport_test SOURCES gl_transport_test.cc DEPS rad_bake rad_testing LABELS gl TIMEOUT 900)
# Bake + trace end to end against the Cycles glossy reference.
rad_gtest(gl_trace_test SOURCES gl_trace_test.cc DEPS rad_bake rad_tracer rad_testing LABELS gl TIMEOUT 900)
rad_gtest(gl_lights_test SOURCES gl_lights_test.cc DEPS rad_testing_scenes LABELS gl TIMEOUT 900)
rad_gtest(gl_sky_test SOURCES gl_sky_test.cc DEPS rad_testing_scenes LABELS gl TIMEOUT 900)
rad_gtest(gl_masks_test SOURCES gl_masks_test.cc DEPS rad_testing_scenes LABELS gl TIMEOUT 900)
rad_gtest(gl_lod_test SOURCES gl_lod_test.cc DEPS rad_bake rad_testing LABELS gl TIMEOUT 900)

add_test(NAME rad_baker_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
set_tests_properties(rad_baker_cli PROPERTIES LABELS gl TIMEOUT 300)
add_test(NAME rad_tracer_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tracer_cli_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
set_tests_properties(rad_tracer_cli PROPERTIES LABELS gl TIMEOUT 300)

# The render service end to end (real processes on loopback; GL bakers on llvmpipe).
add_test(NAME service_integration COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/service_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
set_tests_properties(service_integration PROPERTIES LABELS "gl;service" TIMEOUT 1200 RUN_SERIAL TRUE)

# Jobs that would take the server down: refused at submit, or failed after N crashed planner
# starts (real processes, a 4 GiB address-space limit); texture bombs; workers that misbehave
# on purpose (rad-test-worker): another build, a wrong session, a hung task, a vanished renderer.
add_test(NAME hardening COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/hardening_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
set_tests_properties(hardening PROPERTIES LABELS service TIMEOUT 300)

# --data on a small tmpfs filled up: clear errors, nothing stored corrupted, recovery.
add_test(NAME diskfull COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/diskfull_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
set_tests_properties(diskfull PROPERTIES LABELS service TIMEOUT 300)

# 12 jobs while workers and the server are killed and restarted: nothing lost, outputs
# identical to a clean run, server memory bounded (about 2 minutes).
add_test(NAME chaos COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/chaos_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
set_tests_properties(chaos PROPERTIES LABELS service TIMEOUT 900 RUN_SERIAL TRUE)

# The web UI in a real browser (Debian's chromium via playwright-core, software WebGL) and its
# API with curl: real processes on loopback.
add_test(NAME web_ui COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/web_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
set_tests_properties(web_ui PROPERTIES LABELS "gl;service;web" TIMEOUT 900 RUN_SERIAL TRUE)

# deploy/k8s rendered (render.mjs, and kubectl kustomize where one is installed: they must agree)
# and validated offline (schemas, unknown fields, the binaries' options, probes, grace periods,
# metrics). Needs node, npm and curl (make deps); never skipped.
add_test(NAME k8s_manifests COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/k8s_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
set_tests_properties(k8s_manifests PROPERTIES LABELS deploy TIMEOUT 600)
endif()
