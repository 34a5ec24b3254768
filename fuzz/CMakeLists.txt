# libFuzzer targets, one per hostile input surface. Only with clang: libFuzzer is
# part of its runtime. The top level compiles every library with fuzzer-no-link + ASan + UBSan
# when HB_FUZZ is on, so coverage and sanitizers reach into the code under test.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "HB_FUZZ: the fuzz targets need clang (CC=clang CXX=clang++); skipped")
  return()
endif()

function(hb_add_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE ${ARGN})
endfunction()

hb_add_fuzzer(fuzz_recipe hb_sequencer)
hb_add_fuzzer(fuzz_config hb_sim nlohmann_json::nlohmann_json)
hb_add_fuzzer(fuzz_hmr2300_frames hb_hmr2300_protocol)
hb_add_fuzzer(fuzz_modbus_decode hb_modbus_protocol)
