# One executable per instrument family, so the parts can grow independently. The driver
# tests run the real drivers against the simulators that speak their protocols.
foreach(part sim modbus hmr2300)
  file(GLOB HB_TEST_SOURCES CONFIGURE_DEPENDS ${part}/*.cpp)
  if(HB_TEST_SOURCES)
    hb_add_test(test_instruments_${part} ${HB_TEST_SOURCES})
    target_link_libraries(test_instruments_${part} PRIVATE hb_sim nlohmann_json::nlohmann_json)
    if(NOT part STREQUAL "sim")
      target_link_libraries(test_instruments_${part} PRIVATE hb_${part} hb_sim_servers)
      add_dependencies(test_instruments_${part} bench)
    endif()
  endif()
endforeach()
# File-local helpers of the same names (Bench, error_of) in these and coil_system_test.cpp,
# config_test.cpp: not batched together (cmake/build_speed.cmake).
hb_no_unity(test_instruments_sim sim/sim_instruments_test.cpp sim/faults_test.cpp)
