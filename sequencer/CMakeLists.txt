file(GLOB HB_SEQUENCER_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(hb_sequencer STATIC ${HB_SEQUENCER_SOURCES})
target_include_directories(hb_sequencer PUBLIC include)
target_link_libraries(hb_sequencer PUBLIC hb_instruments PRIVATE nlohmann_json::nlohmann_json)
