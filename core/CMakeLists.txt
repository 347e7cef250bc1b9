# core/: no GL, no gRPC. Four libraries, each using only those before it:
# util < scene < trace < bake (the bake casts shadow rays through the octree; trace knows no bake).
# The commit the binaries are built from: cmake/BuildInfo.cmake at every build (one source
# file, rewritten only when the commit changes; core/util/build_info.h).
set(RAD_BUILD_INFO ${CMAKE_BINARY_DIR}/generated/build_info.cc)
add_custom_target(rad_build_info
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${RAD_BUILD_INFO}
          -P ${PROJECT_SOURCE_DIR}/cmake/BuildInfo.cmake
  BYPRODUCTS ${RAD_BUILD_INFO} COMMENT "" VERBATIM)
rad_library(rad_util
  SOURCES util/crash.cc util/file_util.cc util/logging.cc util/sysinfo.cc util/sha256.cc util/thread_pool.cc util/warm_blocks.cc
          ${RAD_BUILD_INFO}
  DEPS OpenSSL::Crypto absl::status absl::statusor absl::strings glm::glm spdlog::spdlog)
add_dependencies(rad_util rad_build_info)
target_compile_definitions(rad_util PUBLIC RAD_VERSION="${PROJECT_VERSION}")

rad_library(rad_scene
  SOURCES scene/scene.cc scene/scene_loader.cc scene/obj_loader.cc scene/gltf_loader.cc scene/gltf_texture_transform.cc scene/gltf_camera.cc scene/gltf_lights.cc scene/light.cc scene/environment.cc scene/gltf_baked.cc scene/gltf_alpha.cc scene/default_view.cc
          scene/texture_decode.cc scene/scene_files.cc scene/image_io.cc
          scene/job_spec.cc
  DEPS rad_util rad_proto nlohmann_json::nlohmann_json OpenImageIO::OpenImageIO
       tinyobjloader::tinyobjloader TinyGLTF::TinyGLTF)

rad_library(rad_trace_core
  SOURCES trace/octree.cc trace/octree_avx2.cc trace/brdf.cc trace/tiles.cc
  DEPS rad_scene Threads::Threads)
rad_library(rad_bake_core
  SOURCES bake/atlas.cc bake/hemicube.cc bake/gather_lod.cc bake/gather_cull.cc bake/transport.cc bake/lightmap.cc bake/radiosity_solver.cc bake/direct_light.cc bake/punctual_direct.cc
          bake/probes.cc bake/bake_report.cc bake/baked_scene.cc bake/bake_pipeline.cc
  DEPS rad_scene rad_trace_core meshoptimizer::meshoptimizer)

# The octree's 8-wide box tests use GCC vector extensions; -O3 lets them vectorise.
# octree_avx2.cc is the same kernel for AVX2 CPUs (picked at run time); no FMA contraction,
# so both kernels give bit-identical hits.
set_source_files_properties(trace/octree.cc PROPERTIES COMPILE_OPTIONS "-O3;-Wno-psabi;-ffp-contract=off")
set_source_files_properties(trace/octree_avx2.cc PROPERTIES COMPILE_OPTIONS "-O3;-Wno-psabi;-ffp-contract=off;-mavx2;-mfma")
# The transport rows' builder and their application run once a hemicube pixel and once a row
# entry: -O3 is 3-5% more captures/s on the demo (alternated runs); no FMA contraction, so the
# rows' bits are those of -O2.
set_source_files_properties(bake/transport.cc PROPERTIES COMPILE_OPTIONS "-O3;-ffp-contract=off")

# Unit tests next to the code (no GL): also built with ASan/UBSan by `make test`.
rad_gtest(core_tests LABELS core
  SOURCES util/check_test.cc util/sysinfo_test.cc util/thread_pool_test.cc util/warm_blocks_test.cc
          scene/job_spec_test.cc scene/scene_loader_test.cc scene/texture_decode_test.cc scene/default_view_test.cc
          bake/atlas_test.cc bake/baked_scene_test.cc bake/hemicube_test.cc bake/lightmap_test.cc bake/transport_test.cc
          bake/radiosity_solver_test.cc
          trace/brdf_test.cc
  DEPS rad_bake_core rad_trace_core ZLIB::ZLIB)
