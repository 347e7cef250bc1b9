# One place for how the project's own targets are made: include root, warnings as errors
# (third-party headers are SYSTEM), and test registration.
#
#   rad_library(NAME SOURCES a.cc ... DEPS lib ...)       static library, DEPS public
#   rad_executable(NAME SOURCES ... DEPS ...)             binary in build/bin/
#   rad_gtest(NAME SOURCES ... DEPS ... LABELS l TIMEOUT s)  GoogleTest binary + ctest entries

set(RAD_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wno-missing-field-initializers -Werror)

function(rad_library name)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${A_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE ${RAD_WARNINGS})
  target_link_libraries(${name} PUBLIC ${A_DEPS})
endfunction()

function(rad_executable name)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_compile_options(${name} PRIVATE ${RAD_WARNINGS})
  target_link_libraries(${name} PRIVATE ${A_DEPS})
endfunction()

include(GoogleTest)
function(rad_gtest name)
  cmake_parse_arguments(A "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 300)
  endif()
  rad_executable(${name} SOURCES ${A_SOURCES} DEPS ${A_DEPS} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE RAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${A_LABELS}" TIMEOUT ${A_TIMEOUT})
endfunction()
