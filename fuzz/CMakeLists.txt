# libFuzzer targets (RAD_FUZZ=ON, clang): the loaders and decoders that read what clients and
# workers send. `make fuzz` builds them in build-fuzz/ and runs each (FUZZ_SECONDS, default
# 20) on a copy of its seed corpus in fuzz/corpus/<target>/; docs/testing.md has the figures.
foreach(t fuzz_obj fuzz_gltf fuzz_job_spec fuzz_texture fuzz_task)
  rad_executable(${t} SOURCES ${t}.cc DEPS rad_scene rad_rpc_tasks)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
endforeach()
