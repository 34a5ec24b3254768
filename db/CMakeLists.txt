file(GLOB HB_DB_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(hb_db STATIC ${HB_DB_SOURCES})
target_include_directories(hb_db PUBLIC include)
# hb_common for the run's shared words (statuses, event kinds) and the file lock the run lease
# is made of.
target_link_libraries(hb_db PUBLIC SQLite::SQLite3 hb_common)
add_subdirectory(pg)
# Also linked into the central store's module (app/), a shared object.
set_target_properties(hb_db PROPERTIES POSITION_INDEPENDENT_CODE ON)
