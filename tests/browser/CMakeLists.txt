# The station page in headless Chromium (Selenium): real-time runs, so labelled slow (the
# sanitizer pass leaves them out). Screenshots go to browser-artifacts/ in the build folder.
if(EXISTS /usr/bin/python3)
  set(HB_BROWSER_PYTHON /usr/bin/python3)
else()
  set(HB_BROWSER_PYTHON python3)
endif()
foreach(test run abort story)
  add_test(NAME Browser.Station.${test}
           COMMAND ${HB_BROWSER_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_station.py
                   --bench $<TARGET_FILE:bench> --source-dir ${PROJECT_SOURCE_DIR}
                   --artifacts ${CMAKE_BINARY_DIR}/browser-artifacts ${test})
  set_tests_properties(Browser.Station.${test} PROPERTIES LABELS slow TIMEOUT 180
                                                          SKIP_RETURN_CODE 77)
endforeach()
