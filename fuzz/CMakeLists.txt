# One fuzz target per hostile input surface, each built one of two ways:
# - HB_FUZZ (clang only: libFuzzer is part of its runtime): the libFuzzer target, which
#   scripts/fuzz.sh runs. The top level compiles every library with fuzzer-no-link + ASan +
#   UBSan then, so coverage and sanitizers reach into the code under test.
# - otherwise, with the tests: replay_<target>, the same target driven by replay.cpp over its
#   seed corpus and seeded random mutations of it for a few seconds, a ctest (label `fuzz`) of
#   every test run, sanitized in the sanitizer pass. Not coverage-guided: it keeps the seeds
#   and the targets' own checks running on every commit, between runs of the real fuzzer.
if(HB_FUZZ AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "HB_FUZZ: the fuzz targets need clang (CC=clang CXX=clang++); skipped")
  return()
endif()

# name, seconds of replay in the tests, libraries
function(hb_add_fuzzer name seconds)
  if(HB_FUZZ)
    add_executable(${name} ${name}.cpp)
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(${name} PRIVATE ${ARGN})
  elseif(HB_BUILD_TESTS)
    add_executable(replay_${name} ${name}.cpp replay.cpp)
    target_link_libraries(replay_${name} PRIVATE ${ARGN})
    add_test(NAME FuzzReplay.${name}
             COMMAND replay_${name} ${seconds} 1 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
             WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(FuzzReplay.${name} PROPERTIES LABELS fuzz TIMEOUT 120)
  endif()
endfunction()

hb_add_fuzzer(fuzz_json 6 hb_common)
hb_add_fuzzer(fuzz_csv 4 hb_analysis)
hb_add_fuzzer(fuzz_recipe 3 hb_sequencer)
hb_add_fuzzer(fuzz_config 3 hb_sim)
hb_add_fuzzer(fuzz_hmr2300_frames 2 hb_hmr2300_protocol)
hb_add_fuzzer(fuzz_modbus_decode 2 hb_modbus_protocol)
