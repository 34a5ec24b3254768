file(GLOB HB_TEST_SOURCES CONFIGURE_DEPENDS *.cpp)
if(HB_TEST_SOURCES)
  hb_add_test(test_e2e ${HB_TEST_SOURCES})
  target_link_libraries(test_e2e PRIVATE hb_calib hb_db hb_sequencer hb_sim hb_modbus
                                       nlohmann_json::nlohmann_json SQLite::SQLite3)
  add_dependencies(test_e2e bench)
endif()
