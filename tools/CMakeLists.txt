# Programs that measure and print, asserting nothing: the figures behind docs/calibration.md.
find_package(fmt REQUIRED)
add_executable(calibration_floor calibration_floor.cpp)
target_link_libraries(calibration_floor PRIVATE hb_app hb_calib fmt::fmt nlohmann_json::nlohmann_json)
hb_build_paths(calibration_floor)
