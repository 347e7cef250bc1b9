# server/web/: rad-server's web UI and JSON/SSE API (cpp-httplib). The pages and stylesheet in
# web/static/ and esbuild's bundles of web/src/ (three.js from web/node_modules, pinned by
# web/package-lock.json, installed by `make deps`) are compiled into the binary.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

set(web_dir ${PROJECT_SOURCE_DIR}/web)
find_program(RAD_ESBUILD esbuild PATHS ${web_dir}/node_modules/.bin NO_DEFAULT_PATH)
if(NOT RAD_ESBUILD)
  message(FATAL_ERROR "web/node_modules/.bin/esbuild is missing: run `make deps` (npm ci in web/)")
endif()
file(GLOB web_sources CONFIGURE_DEPENDS ${web_dir}/src/*.js)
file(GLOB web_static CONFIGURE_DEPENDS ${web_dir}/static/*)
set(dist ${CMAKE_CURRENT_BINARY_DIR}/dist)
set(bundles ${dist}/dashboard.js ${dist}/job.js ${dist}/viewer.js)
add_custom_command(OUTPUT ${bundles}
  COMMAND ${RAD_ESBUILD} src/dashboard.js src/job.js src/viewer.js --bundle --minify --format=esm
          --target=es2020 --log-level=warning --outdir=${dist}
  WORKING_DIRECTORY ${web_dir}
  DEPENDS ${web_sources} ${web_dir}/package-lock.json
  COMMENT "esbuild: web UI bundles"
  VERBATIM)
string(REPLACE ";" "|" embed_files "${web_static};${bundles}")  # one argument
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc
          -DFILES=${embed_files} -P ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  DEPENDS ${web_static} ${bundles} ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  COMMENT "embedding the web UI"
  VERBATIM)

rad_library(rad_web
  SOURCES web_server.cc web_api.cc metrics_http.cc ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc
  DEPS rad_server PkgConfig::HTTPLIB)
