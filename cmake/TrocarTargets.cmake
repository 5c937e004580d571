# Shared conventions for every trocar target.

# Warnings: one interface target that every trocar target links PRIVATE.
add_library(trocar_warnings INTERFACE)
add_library(trocar::warnings ALIAS trocar_warnings)
target_compile_options(trocar_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion
                            -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual>
  $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion>
  $<$<BOOL:${TROCAR_WERROR}>:-Werror>)
# GCC 12 reports -Wrestrict/-Wstringop-overflow false positives inside libstdc++'s std::string
# at -O2/-O3 (GCC bug 105329, 105651); they are not in our code.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(trocar_warnings INTERFACE
    $<$<COMPILE_LANGUAGE:CXX>:-Wno-restrict -Wno-stringop-overflow>)
endif()

if(TROCAR_SANITIZE)
  add_compile_options(-fsanitize=${TROCAR_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${TROCAR_SANITIZE})
  # Tests that assert real-time accuracy (wall clock, 1 kHz) know the instrumented build cannot
  # keep the period; they still run and assert everything else.
  add_compile_definitions(TROCAR_SANITIZED=1)
endif()

# Adds every immediate subfolder of the current source folder that has a CMakeLists.txt,
# so a component is added by creating its folder. Folder names listed in TROCAR_SKIP_DIRS are
# left out (for building one part of the tree while another is being edited).
set(TROCAR_SKIP_DIRS "" CACHE STRING "Component folder names to leave out of the build")
function(trocar_add_subdirectories)
  file(GLOB children LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
       ${CMAKE_CURRENT_SOURCE_DIR}/*)
  list(SORT children)
  foreach(child IN LISTS children)
    if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${child}
       AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${child}/CMakeLists.txt
       AND NOT child IN_LIST TROCAR_SKIP_DIRS)
      add_subdirectory(${child})
    endif()
  endforeach()
endfunction()

# trocar_add_library(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Creates trocar_<name> with alias trocar::<name>; headers under include/ are PUBLIC.
function(trocar_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  if(ARG_SOURCES)
    add_library(trocar_${name} STATIC ${ARG_SOURCES})
    target_include_directories(trocar_${name} PUBLIC
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    target_link_libraries(trocar_${name} PUBLIC ${ARG_PUBLIC_DEPS}
                          PRIVATE trocar::warnings ${ARG_PRIVATE_DEPS})
  else()
    add_library(trocar_${name} INTERFACE)
    target_include_directories(trocar_${name} INTERFACE
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    target_link_libraries(trocar_${name} INTERFACE ${ARG_PUBLIC_DEPS})
  endif()
  add_library(trocar::${name} ALIAS trocar_${name})
endfunction()

# trocar_add_executable(<name> SOURCES ... [DEPS ...]): an executable in build/bin.
function(trocar_add_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE trocar::warnings ${ARG_DEPS})
endfunction()

# trocar_add_gtest(<name> SOURCES ... [DEPS ...] [LABELS ...] [TIMEOUT s])
# One GoogleTest executable, registered with CTest as one test.
function(trocar_add_gtest name)
  # PAUSE_BACKGROUND: the test keeps a loop on the real clock; it runs through
  # tests/with-background-paused.sh, which stops tools/test.sh's background build meanwhile.
  cmake_parse_arguments(ARG "PAUSE_BACKGROUND" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE trocar::warnings GTest::gtest GTest::gmock GTest::gtest_main
                        ${ARG_DEPS})
  if(ARG_PAUSE_BACKGROUND)
    add_test(NAME ${name} COMMAND ${PROJECT_SOURCE_DIR}/tests/with-background-paused.sh
                                  $<TARGET_FILE:${name}> --gtest_color=no)
  else()
    add_test(NAME ${name} COMMAND ${name} --gtest_color=no)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  set_tests_properties(${name} PROPERTIES TIMEOUT ${ARG_TIMEOUT}
                       LABELS "${ARG_LABELS}")
endfunction()
