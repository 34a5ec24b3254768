# One executable per instrument family, so the parts can grow independently. The driver
# tests run the real drivers against the simulators that speak their protocols.
foreach(part sim modbus hmr2300 scpi)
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
# The supply cage's controller sits on the supply interface; its tests drive it over SCPI and
# in process.
target_link_libraries(test_instruments_scpi PRIVATE hb_scpi_protocol hb_cage)

# The SCPI simulators to a third-party client: PyVISA with its pure-Python backend, the way a
# laboratory script would talk to the supplies.
add_test(NAME Scpi.PyVisaClient
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scpi/pyvisa_client.py
                 --bench $<TARGET_FILE:bench>)
set_tests_properties(Scpi.PyVisaClient PROPERTIES TIMEOUT 60)
# A run on the cage over TCP killed with SIGKILL, then `bench safe` (a few seconds).
add_test(NAME Scpi.KillLeavesCurrentSafeClears
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scpi/pyvisa_client.py
                 --bench $<TARGET_FILE:bench> --source-dir ${PROJECT_SOURCE_DIR} --kill)
set_tests_properties(Scpi.KillLeavesCurrentSafeClears PROPERTIES TIMEOUT 120)
# bench calibrate-coils with the supplies over TCP and the reference over a serial line (socat
# between a pseudo-terminal and the reference's port): the simulator's K found again.
add_test(NAME Scpi.CalibrateCoilsWithASerialReference
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scpi/pyvisa_client.py
                 --bench $<TARGET_FILE:bench> --calibrate-serial)
set_tests_properties(Scpi.CalibrateCoilsWithASerialReference PROPERTIES TIMEOUT 120)
# The quick recipe to its verdict on the cage over TCP: about 50 s of real time.
add_test(NAME Scpi.QuickRecipeOverTcpOnTheCage
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scpi/pyvisa_client.py
                 --bench $<TARGET_FILE:bench> --source-dir ${PROJECT_SOURCE_DIR} --run)
set_tests_properties(Scpi.QuickRecipeOverTcpOnTheCage PROPERTIES TIMEOUT 200 LABELS slow)

# File-local helpers of the same names (Bench, error_of) in these and test_coil_system.cpp,
# test_config.cpp: not batched together (cmake/build_speed.cmake).
hb_no_unity(test_instruments_sim sim/test_sim_instruments.cpp sim/test_faults.cpp)
