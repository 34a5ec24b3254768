# What every part may use: the text shown to people, the file lock both leases are made of,
# the JSON reader every document goes through.
file(GLOB HB_TEST_SOURCES CONFIGURE_DEPENDS *.cpp)
hb_add_test(test_common ${HB_TEST_SOURCES})
target_link_libraries(test_common PRIVATE hb_common)
