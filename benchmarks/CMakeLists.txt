# Each benchmarks/*.cpp is one Google Benchmark executable: bench_<name>.
file(GLOB HB_BENCHMARKS CONFIGURE_DEPENDS *.cpp)
foreach(src ${HB_BENCHMARKS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE benchmark::benchmark SQLite::SQLite3 hb_app hb_sim hb_sim_servers
                                        hb_modbus hb_hmr2300)
  add_dependencies(${name} bench)
  hb_build_paths(${name})
endforeach()

# The central store's benchmarks start their own PostgreSQL cluster, as the fleet tests do.
pkg_check_modules(PQ REQUIRED IMPORTED_TARGET libpq)
target_link_libraries(bench_sync PRIVATE hb_db_pg PkgConfig::PQ SQLite::SQLite3)
target_include_directories(bench_sync PRIVATE ${PROJECT_SOURCE_DIR}/tests/fleet)
