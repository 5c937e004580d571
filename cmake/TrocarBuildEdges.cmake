# The build edges the architecture promises, checked when the project is configured: an edge
# that creeps back (one PUBLIC_DEPS line) fails `cmake` with the path it took, instead of
# surfacing later as a slow rebuild or a tool that needs the tests. Included last from the
# top-level CMakeLists.txt, when every target exists; a check whose target is not part of this
# build (TROCAR_SKIP_DIRS) is skipped.
#
#   trocar::runtime  links no bus (trocar::canopen, trocar::socketcan, trocar::sim_bus,
#                    trocar::ideal_bus):
#                    the control loop runs on any JointBus; trocar::app composes it with them.
#   trocarctl        links no CANopen (trocar::canopen, trocar::socketcan): a DDS client has no
#                    use for them, so without their include directories a CANopen header change
#                    cannot rebuild it.
#   trocar-perf      links no target defined under tests/: it builds with TROCAR_BUILD_TESTS=OFF.

# The targets `target` links, directly or through other targets, as "name<TAB>path": `path` is
# the chain of targets from `target` (aliases resolved, imported targets not followed).
function(_trocar_link_closure target out)
  set(seen "")
  set(result "")
  set(todo "${target}|${target}")
  while(todo)
    list(POP_FRONT todo item)
    string(REPLACE "|" ";" item "${item}")
    list(GET item 0 name)
    list(GET item 1 path)
    get_target_property(aliased ${name} ALIASED_TARGET)
    if(aliased)
      set(name ${aliased})
    endif()
    if(name IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${name})
    list(APPEND result "${name}\t${path}")
    get_target_property(imported ${name} IMPORTED)
    if(imported)
      continue()
    endif()
    get_target_property(type ${name} TYPE)
    set(libs "")
    if(NOT type STREQUAL "INTERFACE_LIBRARY")
      get_target_property(direct ${name} LINK_LIBRARIES)
      if(direct)
        list(APPEND libs ${direct})
      endif()
    endif()
    get_target_property(interface ${name} INTERFACE_LINK_LIBRARIES)
    if(interface)
      list(APPEND libs ${interface})
    endif()
    foreach(lib IN LISTS libs)
      # A static library's private dependencies appear as $<LINK_ONLY:...> in its interface.
      string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" lib "${lib}")
      if(NOT lib MATCHES "^\\$<" AND TARGET ${lib})
        list(APPEND todo "${lib}|${path} -> ${lib}")
      endif()
    endforeach()
  endwhile()
  set(${out} "${result}" PARENT_SCOPE)
endfunction()

# Fails the configuration if `target` links any of the targets after FORBIDDEN, or (UNDER) any
# target defined under that source folder. WHY is the promise, printed with the offending path.
function(_trocar_forbid_links target)
  cmake_parse_arguments(ARG "" "UNDER;WHY" "FORBIDDEN" ${ARGN})
  if(NOT TARGET ${target})
    return()
  endif()
  _trocar_link_closure(${target} closure)
  foreach(entry IN LISTS closure)
    string(REPLACE "\t" ";" entry "${entry}")
    list(GET entry 0 name)
    list(GET entry 1 path)
    if(name STREQUAL target)
      continue()
    endif()
    set(bad FALSE)
    if(name IN_LIST ARG_FORBIDDEN)
      set(bad TRUE)
    elseif(ARG_UNDER)
      get_target_property(imported ${name} IMPORTED)
      get_target_property(dir ${name} SOURCE_DIR)
      if(NOT imported AND dir)
        cmake_path(IS_PREFIX ARG_UNDER "${dir}" NORMALIZE bad)
      endif()
    endif()
    if(bad)
      message(FATAL_ERROR "${target} links ${name} (${path}): ${ARG_WHY}")
    endif()
  endforeach()
endfunction()

_trocar_forbid_links(trocar_runtime
  FORBIDDEN trocar_canopen trocar_socketcan trocar_sim_bus trocar_ideal_bus
  WHY "the runtime knows no backend (trocar::app composes it with them)")
_trocar_forbid_links(trocarctl
  FORBIDDEN trocar_canopen trocar_socketcan
  WHY "trocarctl is a DDS client: a CANopen change must not rebuild it")
_trocar_forbid_links(trocar-perf
  UNDER ${PROJECT_SOURCE_DIR}/tests
  WHY "trocar-perf builds without TROCAR_BUILD_TESTS (its measuring aids live in tools/)")
