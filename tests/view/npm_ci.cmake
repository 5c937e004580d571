# The tests' npm packages (tests/view/package-lock.json) installed with `npm ci` into DIR. Fails
# (and so fails the tests that need them) when npm cannot fetch.
file(MAKE_DIRECTORY ${DIR})
file(COPY ${SRC}/package.json ${SRC}/package-lock.json ${SRC}/fox_client.mjs ${SRC}/browser.mjs
     DESTINATION ${DIR})
execute_process(COMMAND ${NPM} ci --no-audit --no-fund --ignore-scripts
                WORKING_DIRECTORY ${DIR} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "view.npm_ci: `npm ci` in ${DIR} failed (exit ${rc}): the Foxglove client "
                      "and ws of tests/view/package-lock.json could not be installed; the view's "
                      "integration tests cannot run.\n${out}\n${err}")
endif()
message(STATUS "view.npm_ci: installed ${DIR}/node_modules")
