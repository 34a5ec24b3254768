file(GLOB HB_SEQUENCER_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(hb_sequencer STATIC ${HB_SEQUENCER_SOURCES})
target_include_directories(hb_sequencer PUBLIC include)
# calib for the model names and what each model needs of a design; common for reading recipes.
target_link_libraries(hb_sequencer PUBLIC hb_instruments hb_calib hb_common)
