# A coil system made of three current supplies (docs/cage.md), on the supply interface: no
# transport, so the same controller drives the SCPI supplies and the simulated ones; and the
# coil-system calibration that measures it with the reference magnetometer.
add_library(hb_cage STATIC src/supply_cage.cpp src/coil_system_fit.cpp src/coil_system_budget.cpp)
target_include_directories(hb_cage PUBLIC include)
target_link_libraries(hb_cage PUBLIC hb_instruments hb_common PRIVATE Eigen3::Eigen)
