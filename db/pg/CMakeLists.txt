# The fleet's central store on PostgreSQL (libpq): the reader of synced runs, the central
# schema and the sync from a bench's SQLite file. Separate from hb_db so a bench that never
# syncs still builds and runs with SQLite alone in the storage layer.
pkg_check_modules(PQ REQUIRED IMPORTED_TARGET libpq)
find_package(OpenSSL REQUIRED)
file(GLOB HB_DB_PG_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(hb_db_pg STATIC ${HB_DB_PG_SOURCES})
target_include_directories(hb_db_pg PUBLIC include)
target_link_libraries(hb_db_pg PUBLIC hb_db PRIVATE PkgConfig::PQ SQLite::SQLite3 OpenSSL::Crypto)
# Linked into the central store's module (app/), a shared object.
set_target_properties(hb_db_pg PROPERTIES POSITION_INDEPENDENT_CODE ON)
