# The application: the configuration, the instruments a configuration names, the run session
# (run, resume, analysis, certificate and report files), the recorder, the instrument lease
# and the sync to the fleet's central store. Everything `bench` does, without its front ends.
find_package(fmt REQUIRED)
find_package(OpenSSL REQUIRED)
file(GLOB HB_APP_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(hb_app STATIC ${HB_APP_SOURCES})
target_include_directories(hb_app PUBLIC include)
target_link_libraries(hb_app
  PUBLIC hb_report hb_analysis hb_sequencer hb_db hb_calib hb_instruments hb_common
         nlohmann_json::nlohmann_json
  PRIVATE hb_db_pg hb_sim hb_sim_servers hb_modbus hb_hmr2300 fmt::fmt OpenSSL::Crypto uuid)
