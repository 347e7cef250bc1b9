# The thin client: rad (and the client calls the tests and benchmarks use).
add_library(rad_client STATIC client.cc)
target_include_directories(rad_client PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(rad_client PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad_client PUBLIC rad_convert rad_core)

add_executable(rad main.cc)
target_compile_options(rad PRIVATE ${RAD_WARNINGS})
target_link_libraries(rad PRIVATE rad_client CLI11::CLI11)
