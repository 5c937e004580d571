# `npm ci` in DIR with a clear error when npm cannot fetch (offline, registry down).
execute_process(COMMAND ${NPM} ci --no-audit --no-fund --ignore-scripts
                WORKING_DIRECTORY ${DIR} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "trocar-view: `npm ci` in ${DIR} failed (exit ${rc}): the page's charting "
                      "library (uPlot, tools/view/web/package-lock.json) could not be fetched. "
                      "Check the network and the npm registry (npm config get registry), or "
                      "fill npm's cache beforehand.\n${err}")
endif()
