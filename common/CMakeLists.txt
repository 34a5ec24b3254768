# What every part may use: reading JSON documents people write, and addresses (URIs).
add_library(hb_common STATIC src/json_reader.cpp src/uri.cpp)
target_include_directories(hb_common PUBLIC include)
target_link_libraries(hb_common PUBLIC nlohmann_json::nlohmann_json PRIVATE Boost::url)
