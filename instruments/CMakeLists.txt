# Interfaces and shared helpers (clock, fault names).
file(GLOB HB_INSTRUMENTS_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(hb_instruments STATIC ${HB_INSTRUMENTS_SOURCES})
target_include_directories(hb_instruments PUBLIC include)
target_link_libraries(hb_instruments PUBLIC Threads::Threads)

# The simulated bench: physics, device models, in-process instruments.
file(GLOB HB_SIM_SOURCES CONFIGURE_DEPENDS src/sim/*.cpp)
add_library(hb_sim STATIC ${HB_SIM_SOURCES})
target_include_directories(hb_sim PUBLIC include)
target_link_libraries(hb_sim PUBLIC hb_instruments nlohmann_json::nlohmann_json)

# Real drivers and the protocol servers of `bench sim` (issue 3).
file(GLOB HB_MODBUS_SOURCES CONFIGURE_DEPENDS src/modbus/*.cpp)
if(HB_MODBUS_SOURCES)
  add_library(hb_modbus STATIC ${HB_MODBUS_SOURCES})
  target_include_directories(hb_modbus PUBLIC include)
  target_link_libraries(hb_modbus PUBLIC hb_instruments hb_sim PRIVATE PkgConfig::MODBUS)
endif()
file(GLOB HB_HMR2300_SOURCES CONFIGURE_DEPENDS src/hmr2300/*.cpp)
if(HB_HMR2300_SOURCES)
  add_library(hb_hmr2300 STATIC ${HB_HMR2300_SOURCES})
  target_include_directories(hb_hmr2300 PUBLIC include)
  target_link_libraries(hb_hmr2300 PUBLIC hb_instruments hb_sim PRIVATE Boost::headers util)
endif()
