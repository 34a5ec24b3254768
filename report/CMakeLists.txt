# Reports: the report model built from the store, and every format it is rendered in (text,
# Markdown, HTML, PDF, JSON), with their figures; the run data exports. The only part that
# draws (Cairo, Pango). It renders bytes; writing files is the application's.
find_package(fmt REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET GLOBAL cairo pangocairo)
file(GLOB HB_REPORT_SOURCES CONFIGURE_DEPENDS src/*.cpp src/figures/*.cpp)
add_library(hb_report STATIC ${HB_REPORT_SOURCES})
target_include_directories(hb_report PUBLIC include)
target_link_libraries(hb_report
  PUBLIC hb_analysis hb_db hb_common nlohmann_json::nlohmann_json
  PRIVATE hb_calib fmt::fmt PkgConfig::CAIRO)
