# The fleet's central store against a real PostgreSQL server that the tests start themselves
# (pg_cluster.hpp). One process runs all of a group's tests, so one cluster serves them:
# initdb costs seconds, a test a fraction of one.
pkg_check_modules(PQ REQUIRED IMPORTED_TARGET libpq)
file(GLOB HB_FLEET_TEST_SOURCES CONFIGURE_DEPENDS *.cpp)
add_executable(test_fleet ${HB_FLEET_TEST_SOURCES})
target_include_directories(test_fleet PRIVATE ${PROJECT_SOURCE_DIR}/tests/e2e)
target_link_libraries(test_fleet PRIVATE hb_app hb_db_pg hb_db PkgConfig::PQ SQLite::SQLite3
                                         nlohmann_json::nlohmann_json GTest::gtest
                                         GTest::gtest_main)
hb_build_paths(test_fleet)
add_dependencies(test_fleet bench)
# The kill-and-rerun tests run many syncs and kills against a server: several seconds, no
# memory question the sanitizer pass would answer better than the first pass.
add_test(NAME Fleet.Central COMMAND test_fleet --gtest_filter=-FleetKill.*)
add_test(NAME Fleet.Kill COMMAND test_fleet --gtest_filter=FleetKill.*)
set_tests_properties(Fleet.Central Fleet.Kill PROPERTIES TIMEOUT 300)
set_tests_properties(Fleet.Kill PROPERTIES LABELS slow)
# Concurrent first syncs on a pg_virtualenv cluster, whose commits are as slow as a real
# server's (the test cluster's, without fsync, seldom let the race show).
add_test(NAME Fleet.ConcurrentFirstSync
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/concurrent_first_sync.sh $<TARGET_FILE:bench>
                 ${PROJECT_SOURCE_DIR}/recipes/quick.json)
set_tests_properties(Fleet.ConcurrentFirstSync PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)
