# Reports: the report model built from the store, and every format it is rendered in (text,
# Markdown, HTML, PDF, JSON), with their figures; the run data exports. The only part that
# draws (Cairo, Pango). It renders bytes; writing files is the application's.
find_package(fmt REQUIRED)
find_package(OpenSSL REQUIRED)  # base64 of the HTML page's figures
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET GLOBAL cairo pangocairo)
file(GLOB HB_REPORT_SOURCES CONFIGURE_DEPENDS src/*.cpp src/figures/*.cpp)
add_library(hb_report STATIC ${HB_REPORT_SOURCES})
target_include_directories(hb_report PUBLIC include)
# Each renderer has its own file-local header(), verdict(), validation(), kAxis...: the ones
# whose names meet another file's are compiled alone (cmake/build_speed.cmake); model.cpp's
# figures() would meet the namespace hb::report::figures.
hb_no_unity(hb_report src/render_pdf.cpp src/render_text.cpp src/export.cpp src/model.cpp
            src/figures/report_figures.cpp)
target_link_libraries(hb_report
  PUBLIC hb_analysis hb_db hb_common nlohmann_json::nlohmann_json
  PRIVATE hb_calib hb_instruments fmt::fmt PkgConfig::CAIRO OpenSSL::Crypto)
