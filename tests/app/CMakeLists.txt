# The application's parts without spawning `bench`: configuration, recorder, instrument lease.
file(GLOB HB_TEST_SOURCES CONFIGURE_DEPENDS *.cpp)
hb_add_test(test_app ${HB_TEST_SOURCES})
target_link_libraries(test_app PRIVATE hb_app hb_sim)
target_include_directories(test_app PRIVATE ${PROJECT_SOURCE_DIR}/tests/db
                                            ${PROJECT_SOURCE_DIR}/tests/support)

# The Monte-Carlo of the coil-system calibration's coverage: a hundred simulated sweeps, so
# its own executable with the label `slow` (ctest -LE slow leaves it out).
add_executable(test_coil_coverage slow/test_coil_coverage.cpp)
target_link_libraries(test_coil_coverage PRIVATE GTest::gtest GTest::gtest_main hb_app hb_sim)
target_include_directories(test_coil_coverage PRIVATE ${PROJECT_SOURCE_DIR}/tests/db)
hb_build_paths(test_coil_coverage)
gtest_discover_tests(test_coil_coverage DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS slow)
