# What every part may use: reading JSON documents people write, addresses (URIs), CSV as
# spreadsheets write it, the refusals of bad input, the software's version, the text shown
# to people (durations) and the file lock the leases are made of.
find_package(fmt REQUIRED)

# The version and commit, looked up at every build (the commit changes without a re-configure).
set(HB_VERSION_CPP ${CMAKE_CURRENT_BINARY_DIR}/version_info.cpp)
add_custom_target(hb_version_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -DOUT=${HB_VERSION_CPP} -P ${PROJECT_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${HB_VERSION_CPP}
  COMMENT "" VERBATIM)

add_library(hb_common STATIC src/json_reader.cpp src/uri.cpp src/csv.cpp src/run_words.cpp
                             src/text.cpp src/file_lock.cpp src/dates.cpp ${HB_VERSION_CPP})
add_dependencies(hb_common hb_version_info)
# Changes with every commit: its own small object, so a commit recompiles only that.
set_source_files_properties(${HB_VERSION_CPP} PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
target_include_directories(hb_common PUBLIC include)
# fmt for csv.cpp: in a unity build its code is in the one object every user of hb_common links.
find_package(fmt REQUIRED)
target_link_libraries(hb_common PUBLIC nlohmann_json::nlohmann_json
                                PRIVATE Boost::url fmt::fmt)
# Also linked into the central store's module (app/), a shared object.
set_target_properties(hb_common PROPERTIES POSITION_INDEPENDENT_CODE ON)
