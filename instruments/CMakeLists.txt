# The instruments part. Interfaces first; every real driver and every simulator implements
# them side by side, and no driver library links a simulator (docs/architecture.md).

# Interfaces, time, and the sensor facts every layer shares.
add_library(hb_instruments STATIC src/clock.cpp src/types.cpp src/sensor_catalog.cpp
                                  src/chamber.cpp)
target_include_directories(hb_instruments PUBLIC include)
target_link_libraries(hb_instruments PUBLIC Threads::Threads)

# Protocol layers, shared by a driver and the simulator that speaks its protocol: the Modbus
# register map and packing (headers only), HMR2300 framing and parsing.
add_library(hb_modbus_protocol INTERFACE)
target_link_libraries(hb_modbus_protocol INTERFACE hb_instruments)
add_library(hb_hmr2300_protocol STATIC src/hmr2300/protocol.cpp src/hmr2300/frame_parser.cpp)
target_link_libraries(hb_hmr2300_protocol PUBLIC hb_instruments hb_common)
# Both files have a file-local trim(): not batched together (cmake/build_speed.cmake).
hb_no_unity(hb_hmr2300_protocol src/hmr2300/protocol.cpp)
# SCPI program messages, replies and header matching, for the driver and the simulators.
add_library(hb_scpi_protocol STATIC src/scpi/protocol.cpp)
target_link_libraries(hb_scpi_protocol PUBLIC hb_instruments)

# Real drivers.
add_library(hb_modbus STATIC src/modbus/connection.cpp src/modbus/coil_controller.cpp
                             src/modbus/endpoint.cpp src/modbus/chamber.cpp)
target_link_libraries(hb_modbus PUBLIC hb_modbus_protocol hb_common PRIVATE PkgConfig::MODBUS)
add_library(hb_hmr2300 STATIC src/hmr2300/hmr2300.cpp)
target_link_libraries(hb_hmr2300 PUBLIC hb_hmr2300_protocol PRIVATE Boost::headers)
add_library(hb_scpi STATIC src/scpi/endpoint.cpp src/scpi/session.cpp src/scpi/instruments.cpp)
target_link_libraries(hb_scpi PUBLIC hb_scpi_protocol hb_common PRIVATE Boost::headers)

# The simulated bench: one physics model, its in-process instruments and its configuration.
file(GLOB HB_SIM_SOURCES CONFIGURE_DEPENDS src/sim/*.cpp)
add_library(hb_sim STATIC ${HB_SIM_SOURCES})
target_link_libraries(hb_sim PUBLIC hb_instruments hb_common)

# The same physics behind the real protocols (`bench sim`): a Modbus TCP server and an
# HMR2300 on a pseudo-terminal.
add_library(hb_sim_servers STATIC src/sim_servers/modbus_server.cpp
                                  src/sim_servers/modbus_register_bank.cpp
                                  src/sim_servers/hmr2300_pty.cpp
                                  src/sim_servers/scpi_server.cpp
                                  src/sim_servers/chamber_server.cpp
                                  src/sim_servers/tcp_listen.cpp)
target_link_libraries(hb_sim_servers PUBLIC hb_sim PRIVATE hb_modbus_protocol hb_hmr2300_protocol
                                                           hb_scpi_protocol Boost::headers
                                                           PkgConfig::MODBUS util)
# Both Modbus files have a file-local Vec3: not batched together.
hb_no_unity(hb_sim_servers src/sim_servers/modbus_server.cpp)
# The chamber's server has its own file-local Exception and kUnitNone, as the register bank.
hb_no_unity(hb_sim_servers src/sim_servers/chamber_server.cpp)
# Both Modbus drivers have a file-local number_text().
hb_no_unity(hb_modbus src/modbus/chamber.cpp)
