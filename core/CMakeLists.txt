add_library(rad_core STATIC
  atlas.cc
  bake_report.cc
  baked_scene.cc
  brdf.cc
  crash.cc
  file_util.cc
  direct_light.cc
  image_io.cc
  job_spec.cc
  lightmap.cc
  logging.cc
  octree.cc
  octree_avx2.cc
  probes.cc
  procedural.cc
  radiosity_solver.cc
  scene.cc
  scene_loader.cc
  scene_files.cc
  sysinfo.cc)
target_include_directories(rad_core PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(rad_core PRIVATE ${RAD_WARNINGS})
# The octree's 8-wide box tests use GCC vector extensions; -O3 lets them vectorise.
# octree_avx2.cc is the same kernel for AVX2 CPUs (picked at run time); no FMA contraction,
# so both kernels give bit-identical hits.
set_source_files_properties(octree.cc PROPERTIES COMPILE_OPTIONS "-O3;-Wno-psabi;-ffp-contract=off")
set_source_files_properties(octree_avx2.cc PROPERTIES COMPILE_OPTIONS "-O3;-Wno-psabi;-ffp-contract=off;-mavx2;-mfma")
target_link_libraries(rad_core PUBLIC rad_proto absl::status absl::statusor absl::strings glm::glm
  nlohmann_json::nlohmann_json OpenImageIO::OpenImageIO tinyobjloader::tinyobjloader TinyGLTF::TinyGLTF
  spdlog::spdlog)
target_compile_definitions(rad_core PUBLIC RAD_VERSION="${PROJECT_VERSION}" RAD_GIT_COMMIT="${RAD_GIT_COMMIT}")

# Unit tests next to the code (no GL): also built with ASan/UBSan by `make test`.
add_executable(core_tests
  atlas_test.cc
  brdf_test.cc
  job_spec_test.cc
  lightmap_test.cc
  octree_test.cc
  radiosity_solver_test.cc
  scene_loader_test.cc
  sysinfo_test.cc)
target_compile_options(core_tests PRIVATE ${RAD_WARNINGS})
target_link_libraries(core_tests PRIVATE rad_core GTest::gtest_main)
target_compile_definitions(core_tests PRIVATE RAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
include(GoogleTest)
gtest_discover_tests(core_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS core)
