cmake_minimum_required(VERSION 3.25)
project(radiosity VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

# RAD_SANITIZE=ON builds only the core library and its unit tests with ASan/UBSan
# (make test runs this as a second, small configuration).
option(RAD_SANITIZE "Build the CPU unit tests (core, tracer) with AddressSanitizer and UBSan" OFF)
option(RAD_BUILD_GL "Build the GL baker and its tests" ON)
# RAD_FUZZ=ON (with clang): the libFuzzer targets in fuzz/ with ASan/UBSan (make fuzz).
option(RAD_FUZZ "Build the libFuzzer targets (clang)" OFF)

include(cmake/RadTargets.cmake)
if(RAD_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  set(RAD_BUILD_GL OFF)
endif()
if(RAD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "RAD_FUZZ needs clang: cmake -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  set(RAD_BUILD_GL OFF)
endif()

find_package(Protobuf REQUIRED)            # MODULE mode: Debian ships no config package
find_package(gRPC CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)             # SHA-256 (core/util/sha256.h)
find_package(SQLite3 REQUIRED)             # the server's job store
find_package(absl CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)
find_package(glm CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(tinyobjloader CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
find_package(meshoptimizer CONFIG REQUIRED)  # the gather's level of detail (core/bake/gather_lod.h)
find_package(OpenImageIO CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(GTest CONFIG REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)                # tests only: CRCs of hand-made PNG headers
find_package(PkgConfig REQUIRED)          # cpp-httplib (the web UI, server/web/)
find_package(embree 3 CONFIG REQUIRED)  # test oracle and benchmark baseline only

# OpenImageIO's imported target names a missing /usr/include/opencv4: drop it.
foreach(prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
  get_target_property(dirs OpenImageIO::OpenImageIO ${prop})
  if(dirs)
    list(FILTER dirs EXCLUDE REGEX "opencv")
    set_target_properties(OpenImageIO::OpenImageIO PROPERTIES ${prop} "${dirs}")
  endif()
endforeach()

enable_testing()

if(RAD_BUILD_GL)
  find_package(OpenGL REQUIRED COMPONENTS EGL OpenGL)
endif()

# Layers, bottom up (docs/architecture.md; tests/layering_test.sh enforces the direction):
# proto < core (util < scene < bake | trace) < cas < rpc < server | worker ; client uses rpc.
# testing/ is test-only. worker/ and tests/ build their GL parts only with RAD_BUILD_GL (the
# sanitizer build still builds the CPU tracer and its tests).
add_subdirectory(proto)
add_subdirectory(core)
add_subdirectory(cas)
add_subdirectory(rpc)
add_subdirectory(testing)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(worker)
add_subdirectory(tests)
if(RAD_BUILD_GL)
  add_subdirectory(bench)
endif()
if(RAD_FUZZ)
  add_subdirectory(fuzz)
endif()
