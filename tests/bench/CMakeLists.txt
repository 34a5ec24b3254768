file(GLOB HB_TEST_SOURCES CONFIGURE_DEPENDS *.cpp)
hb_add_test(test_bench ${HB_TEST_SOURCES})
target_link_libraries(test_bench PRIVATE hb_bench hb_sim PkgConfig::CAIRO)
target_include_directories(test_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/db
                                              ${PROJECT_SOURCE_DIR}/bench/src)
