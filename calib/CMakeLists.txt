file(GLOB HB_CALIB_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(hb_calib STATIC ${HB_CALIB_SOURCES})
target_include_directories(hb_calib PUBLIC include)
target_link_libraries(hb_calib PUBLIC Eigen3::Eigen PRIVATE Boost::headers)
