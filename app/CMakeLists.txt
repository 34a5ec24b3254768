# The application: the configuration, the instruments a configuration names, the run session
# (run, resume, analysis, certificate and report files), the recorder, the instrument lease
# and the sync to the fleet's central store. Everything `bench` does, without its front ends.
find_package(fmt REQUIRED)
# GLib (already loaded with Pango) for SHA-256: OpenSSL's digests first initialise the whole
# library, about 1.5 ms of every run's start for the hash of a recipe.
pkg_check_modules(GLIB REQUIRED IMPORTED_TARGET glib-2.0)
file(GLOB HB_APP_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(hb_app STATIC ${HB_APP_SOURCES})
target_include_directories(hb_app PUBLIC include
  PRIVATE $<TARGET_PROPERTY:hb_db_pg,INTERFACE_INCLUDE_DIRECTORIES>)
target_link_libraries(hb_app
  PUBLIC hb_report hb_analysis hb_sequencer hb_db hb_calib hb_instruments hb_common
         nlohmann_json::nlohmann_json
  PRIVATE hb_sim hb_sim_servers hb_modbus hb_hmr2300 hb_scpi hb_cage fmt::fmt PkgConfig::GLIB uuid
          ${CMAKE_DL_LIBS})

# The central store's support on libpq, as a module the application loads when a central
# store is first named (include/hb/app/central_module.hpp says why). It lands beside the
# programs, where the loader looks first.
add_library(hb_central MODULE central/central_store_module.cpp)
set_target_properties(hb_central PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(hb_central PRIVATE include)
target_link_libraries(hb_central PRIVATE hb_db_pg hb_db hb_common nlohmann_json::nlohmann_json)
if(NOT HB_SANITIZE)
  # Everything the module calls must be in it or in a library it names.
  target_link_options(hb_central PRIVATE -Wl,--no-undefined)
endif()
