# Installs tools/ros2/node's npm packages from its lock file into the build tree (ctest fixture
# ros2_node): `npm ci` into DEST, so the test uses exactly the locked versions and never a
# developer's node_modules. Fails, never skips: without the packages the ROS 2 bytes cannot be
# checked by decoders that are not ours.
# -DSRC=<tools/ros2/node> -DDEST=<build dir> -DNPM=<npm or NPM-NOTFOUND>
if(NOT NPM OR NPM MATCHES "NOTFOUND")
  message(FATAL_ERROR "tests/ros2_foxglove: npm not found: the ROS 2 profile test needs the npm packages of "
          "${SRC}/package-lock.json (install node and npm: tools/bootstrap.sh)")
endif()
file(MAKE_DIRECTORY ${DEST})
file(COPY ${SRC}/package.json ${SRC}/package-lock.json DESTINATION ${DEST})
execute_process(COMMAND ${NPM} ci --no-audit --no-fund --loglevel=error
                WORKING_DIRECTORY ${DEST} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "tests/ros2_foxglove: `npm ci` of ${SRC}/package-lock.json into ${DEST} failed "
          "(${rc}): the ROS 2 profile test cannot run without @foxglove/rosmsg2-serialization, "
          "@foxglove/rosmsg-msgs-common and @foxglove/rosmsg (is the npm registry reachable?)\n"
          "${out}${err}")
endif()
foreach(pkg rosmsg2-serialization rosmsg-msgs-common rosmsg)
  if(NOT EXISTS ${DEST}/node_modules/@foxglove/${pkg}/package.json)
    message(FATAL_ERROR "tests/ros2_foxglove: `npm ci` succeeded but @foxglove/${pkg} is not in "
            "${DEST}/node_modules")
  endif()
endforeach()
message(STATUS "tests/ros2_foxglove: npm packages installed into ${DEST}/node_modules")
