# The station's API through the real `bench serve`, with a Beast client.
file(GLOB HB_TEST_SOURCES CONFIGURE_DEPENDS *.cpp)
hb_add_test(test_server ${HB_TEST_SOURCES})
target_link_libraries(test_server PRIVATE Boost::headers Threads::Threads nlohmann_json::nlohmann_json
                                          SQLite::SQLite3)
add_dependencies(test_server bench)
