file(GLOB HB_TEST_SOURCES CONFIGURE_DEPENDS *.cpp)
if(HB_TEST_SOURCES)
  hb_add_test(test_e2e ${HB_TEST_SOURCES})
  target_link_libraries(test_e2e PRIVATE hb_calib hb_db hb_sequencer hb_sim hb_modbus
                                       nlohmann_json::nlohmann_json SQLite::SQLite3)
  add_dependencies(test_e2e bench)
  # File-local helpers of the same names as test_paper_run.cpp's (kSigmas, paper_sigmas, vec):
  # not batched with it (cmake/build_speed.cmake).
  hb_no_unity(test_e2e test_resume.cpp test_real_protocols.cpp)
endif()

# The Monte-Carlo checks of the uncertainty budget: hundreds of simulated paper runs, so
# their own executable with the label `slow` (ctest -LE slow leaves them out).
file(GLOB HB_MC_SOURCES CONFIGURE_DEPENDS monte_carlo/*.cpp)
if(HB_MC_SOURCES)
  add_executable(test_e2e_monte_carlo ${HB_MC_SOURCES})
  target_link_libraries(test_e2e_monte_carlo PRIVATE GTest::gtest GTest::gtest_main hb_calib
                                                     hb_sequencer hb_sim)
  target_include_directories(test_e2e_monte_carlo PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  hb_build_paths(test_e2e_monte_carlo)
  gtest_discover_tests(test_e2e_monte_carlo DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 600 LABELS slow)
endif()
