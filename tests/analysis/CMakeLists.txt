# The analysis on runs the application records on the in-process simulated bench.
file(GLOB HB_TEST_SOURCES CONFIGURE_DEPENDS *.cpp)
hb_add_test(test_analysis ${HB_TEST_SOURCES})
target_link_libraries(test_analysis PRIVATE hb_analysis hb_app hb_sim SQLite::SQLite3)
target_include_directories(test_analysis PRIVATE ${PROJECT_SOURCE_DIR}/tests/db
                                                 ${PROJECT_SOURCE_DIR}/tests/support)
