# One GoogleTest executable per part; tests mirror the parts.
function(hb_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE
    HB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    HB_BENCH_EXE="$<TARGET_FILE:bench>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

add_subdirectory(calib)
add_subdirectory(db)
add_subdirectory(instruments)
add_subdirectory(sequencer)
add_subdirectory(analysis)
add_subdirectory(app)
add_subdirectory(e2e)
add_subdirectory(server)
add_subdirectory(browser)
add_subdirectory(fleet)
add_subdirectory(recipes)
add_subdirectory(architecture)
add_subdirectory(report)
add_subdirectory(install)
