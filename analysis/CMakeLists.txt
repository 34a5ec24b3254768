# The analysis of a recorded run: the fits and the validation on its stored dwells, the
# station's uncertainty terms, correction of readings, and the calibration document that is
# the contract between the analysis, the store and the reports.
find_package(fmt REQUIRED)
file(GLOB HB_ANALYSIS_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(hb_analysis STATIC ${HB_ANALYSIS_SOURCES})
target_include_directories(hb_analysis PUBLIC include)
target_link_libraries(hb_analysis
  PUBLIC hb_calib hb_db hb_common nlohmann_json::nlohmann_json
  PRIVATE hb_instruments fmt::fmt)
