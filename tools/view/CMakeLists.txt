# trocar-view: the read-only live view (Foxglove WebSocket protocol and its own page). The
# component library trocar::view holds the protocol, the per-client queues, the channels' JSON,
# the server and the DDS side; trocar-view is its thin main.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
# websocketpp and asio are header-only (libwebsocketpp-dev, libasio-dev): checked here so a
# machine without them fails at configure time with the package to install.
find_path(TROCAR_WEBSOCKETPP_INCLUDE websocketpp/server.hpp)
find_path(TROCAR_ASIO_INCLUDE asio.hpp)
if(NOT TROCAR_WEBSOCKETPP_INCLUDE OR NOT TROCAR_ASIO_INCLUDE)
  message(FATAL_ERROR "trocar-view needs websocketpp and standalone asio: apt-get install "
                      "libwebsocketpp-dev libasio-dev (tools/bootstrap.sh)")
endif()
find_package(Threads REQUIRED)
include(GNUInstallDirs)

trocar_add_library(view
  SOURCES src/view_config.cpp src/client_queue.cpp src/channels.cpp src/protocol.cpp
    src/server.cpp src/dds_source.cpp
  PUBLIC_DEPS trocar::dds
  PRIVATE_DEPS trocar::base trocar::bridge nlohmann_json::nlohmann_json Threads::Threads)
target_include_directories(trocar_view SYSTEM PRIVATE ${TROCAR_WEBSOCKETPP_INCLUDE}
                           ${TROCAR_ASIO_INCLUDE})
target_compile_definitions(trocar_view PRIVATE ASIO_STANDALONE)
# websocketpp 0.8.2 does not compile as C++20 (constructors spelt with template ids): the one
# file that includes it is C++17 (its headers, channels.hpp, protocol.hpp, server.hpp, are too).
set_source_files_properties(src/server.cpp PROPERTIES COMPILE_OPTIONS -std=c++17)
trocar_add_executable(trocar-view SOURCES src/main.cpp DEPS trocar::view trocar::base CLI11::CLI11)

# The page: its own files plus uPlot, vendored at build time from the committed lock file
# (npm ci into the build tree; no CDN at run time). Lands in build/share/trocar-view, which is
# <executable>/../share/trocar-view, where trocar-view looks by default.
find_program(TROCAR_NPM npm)
if(NOT TROCAR_NPM)
  message(FATAL_ERROR "trocar-view's page needs npm (to vendor uPlot at build time): apt-get "
                      "install npm (tools/bootstrap.sh)")
endif()
set(_view_web_out ${PROJECT_BINARY_DIR}/share/trocar-view)
set(_view_npm_dir ${CMAKE_CURRENT_BINARY_DIR}/npm)
set(_view_src ${CMAKE_CURRENT_SOURCE_DIR}/web)
add_custom_command(
  OUTPUT ${_view_npm_dir}/node_modules/uplot/dist/uPlot.iife.min.js
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_view_npm_dir}
  COMMAND ${CMAKE_COMMAND} -E copy ${_view_src}/package.json ${_view_src}/package-lock.json
          ${_view_npm_dir}
  COMMAND ${CMAKE_COMMAND} -DNPM=${TROCAR_NPM} -DDIR=${_view_npm_dir}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/npm_ci.cmake
  DEPENDS ${_view_src}/package.json ${_view_src}/package-lock.json
          ${CMAKE_CURRENT_SOURCE_DIR}/npm_ci.cmake
  COMMENT "trocar-view: npm ci (uPlot, from web/package-lock.json)"
  VERBATIM)
add_custom_command(
  OUTPUT ${_view_web_out}/index.html ${_view_web_out}/view.js ${_view_web_out}/uPlot.iife.min.js
         ${_view_web_out}/uPlot.min.css
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_view_web_out}
  COMMAND ${CMAKE_COMMAND} -E copy ${_view_src}/index.html ${_view_src}/view.js ${_view_web_out}
  COMMAND ${CMAKE_COMMAND} -E copy ${_view_npm_dir}/node_modules/uplot/dist/uPlot.iife.min.js
          ${_view_npm_dir}/node_modules/uplot/dist/uPlot.min.css ${_view_web_out}
  DEPENDS ${_view_src}/index.html ${_view_src}/view.js
          ${_view_npm_dir}/node_modules/uplot/dist/uPlot.iife.min.js
  VERBATIM)
add_custom_target(trocar-view-web ALL DEPENDS ${_view_web_out}/index.html)
add_dependencies(trocar-view trocar-view-web)

install(TARGETS trocar-view RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)
install(DIRECTORY ${_view_web_out}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/trocar-view
        COMPONENT tools)
