find_package(nlohmann_json REQUIRED)

# The `ratslam` host tool.
add_library(ratslam_tools STATIC replay.cpp calibrate_vo.cpp convert.cpp demo.cpp demo_figures.cpp plot_map.cpp sequence.cpp shared_session.cpp merge_maps.cpp fleet.cpp)
target_include_directories(ratslam_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ratslam_tools
  PUBLIC ratslam_core ratslam_io ratslam_sim ratslam_eval
  PRIVATE ratslam_flags nlohmann_json::nlohmann_json)

add_executable(ratslam main.cpp)
target_link_libraries(ratslam PRIVATE ratslam_tools ratslam_flags)
