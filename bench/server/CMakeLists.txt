# The operator station (`bench serve`): HTTP on Boost.Beast, the page's files built in.
file(GLOB HB_WEB_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/web/*)
set(HB_WEB_CPP ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
add_custom_command(
  OUTPUT ${HB_WEB_CPP}
  COMMAND ${CMAKE_COMMAND} "-DFILES=${HB_WEB_FILES}" -DWEB_DIR=${PROJECT_SOURCE_DIR}/bench/web
          -DOUT=${HB_WEB_CPP} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  DEPENDS ${HB_WEB_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  COMMENT "Embedding the station page" VERBATIM)

file(GLOB HB_SERVER_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(hb_server STATIC ${HB_SERVER_SOURCES} ${HB_WEB_CPP})
target_include_directories(hb_server PUBLIC include PRIVATE src)
# The page's bytes on their own; api.cpp and instrument_view.cpp have file-local helpers of the
# same names as others' (lower, vec), so they are not batched either (cmake/build_speed.cmake).
set_source_files_properties(${HB_WEB_CPP} PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
hb_no_unity(hb_server src/api.cpp src/instrument_view.cpp)
target_link_libraries(hb_server
  PUBLIC hb_app
  PRIVATE hb_report hb_analysis hb_common Boost::headers Boost::url Threads::Threads fmt::fmt nlohmann_json::nlohmann_json)
