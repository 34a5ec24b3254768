# The report model and its renderers on recorded runs, and the figures' drawing.
file(GLOB HB_TEST_SOURCES CONFIGURE_DEPENDS *.cpp)
hb_add_test(test_report ${HB_TEST_SOURCES})
target_link_libraries(test_report PRIVATE hb_report hb_app hb_sim PkgConfig::CAIRO)
target_include_directories(test_report PRIVATE ${PROJECT_SOURCE_DIR}/tests/db
                                               ${PROJECT_SOURCE_DIR}/tests/support
                                               ${PROJECT_SOURCE_DIR}/report/src)

# The HTML report opened in a real browser (headless Chromium through chromedriver).
if(EXISTS /usr/bin/python3)
  set(HB_REPORT_PYTHON /usr/bin/python3)
else()
  set(HB_REPORT_PYTHON python3)
endif()
add_test(NAME Report.HtmlInChromiumHasNoConsoleErrorAndPrintsWhole
         COMMAND ${HB_REPORT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_html_in_browser.py
                 --bench $<TARGET_FILE:bench> --source-dir ${PROJECT_SOURCE_DIR}
                 --artifacts ${CMAKE_BINARY_DIR}/artifacts/report)
set_tests_properties(Report.HtmlInChromiumHasNoConsoleErrorAndPrintsWhole PROPERTIES TIMEOUT 120)
