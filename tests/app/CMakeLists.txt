# The application's parts without spawning `bench`: configuration, recorder, instrument lease.
file(GLOB HB_TEST_SOURCES CONFIGURE_DEPENDS *.cpp)
hb_add_test(test_app ${HB_TEST_SOURCES})
target_link_libraries(test_app PRIVATE hb_app hb_sim)
target_include_directories(test_app PRIVATE ${PROJECT_SOURCE_DIR}/tests/db
                                            ${PROJECT_SOURCE_DIR}/tests/support)
