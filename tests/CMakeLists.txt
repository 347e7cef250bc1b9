include(GoogleTest)
# The tracer's CPU tests (octree against Embree as an oracle, shading, tiles).
add_executable(trace_tests octree_embree_test.cc tracer_test.cc)
target_compile_options(trace_tests PRIVATE ${RAD_WARNINGS})
target_link_libraries(trace_tests PRIVATE rad_trace embree GTest::gtest_main)
target_compile_definitions(trace_tests PRIVATE RAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(trace_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS trace TIMEOUT 900)

# The service side (no GL): blob store and BlobService over loopback gRPC.
add_executable(service_tests blob_service_test.cc job_store_test.cc render_service_test.cc)
target_compile_options(service_tests PRIVATE ${RAD_WARNINGS})
target_link_libraries(service_tests PRIVATE rad_server GTest::gtest_main)
gtest_discover_tests(service_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS service TIMEOUT 300)

if(RAD_BUILD_GL)
# GL tests (Mesa llvmpipe through EGL; no GPU needed) and whole-process tests.
function(rad_gl_test name)
  add_executable(${name} ${name}.cc)
  target_compile_options(${name} PRIVATE ${RAD_WARNINGS})
  target_link_libraries(${name} PRIVATE rad_bake GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE RAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS gl TIMEOUT 900)
endfunction()
rad_gl_test(gl_form_factor_test)
rad_gl_test(gl_bake_test)
add_test(NAME rad_baker_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
set_tests_properties(rad_baker_cli PROPERTIES LABELS gl TIMEOUT 300)

# Bake + trace end to end against the Cycles glossy reference (needs GL: llvmpipe).
add_executable(gl_trace_test gl_trace_test.cc)
target_compile_options(gl_trace_test PRIVATE ${RAD_WARNINGS})
target_link_libraries(gl_trace_test PRIVATE rad_bake rad_trace GTest::gtest_main)
target_compile_definitions(gl_trace_test PRIVATE RAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(gl_trace_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS gl TIMEOUT 900)
add_test(NAME rad_tracer_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tracer_cli_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
set_tests_properties(rad_tracer_cli PROPERTIES LABELS gl TIMEOUT 300)
endif()

# The render service end to end (real processes on loopback; GL bakers on llvmpipe).
if(RAD_BUILD_GL)
  add_test(NAME service_integration COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/service_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
  set_tests_properties(service_integration PROPERTIES LABELS "gl;service" TIMEOUT 1200 RUN_SERIAL TRUE)
endif()

# deploy/k8s rendered with kubectl kustomize and validated offline (schemas, unknown fields, the
# binaries' options, probes, grace periods, metrics); exit 77 = skipped without kubectl/node.
if(RAD_BUILD_GL)
  add_test(NAME k8s_manifests COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/k8s_test.sh ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
  set_tests_properties(k8s_manifests PROPERTIES LABELS deploy TIMEOUT 600 SKIP_RETURN_CODE 77)
endif()
