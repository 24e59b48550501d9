add_library(keyhole_core STATIC
  scene/scene.cpp
  scene/defaults.cpp
  scene/tree.cpp
  scene/parse.cpp
  scene/campaign.cpp
  control/linalg.cpp
  control/controller.cpp
  orifice/orifice.cpp
  robot/kinematics.cpp
  robot/apollo.cpp
  sim/model.cpp
  sim/trial.cpp
  sim/metrics.cpp
  plot/plot.cpp
  sim/run.cpp
  io/outputs.cpp
)
target_include_directories(keyhole_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(keyhole_core PUBLIC Eigen3::Eigen PkgConfig::BULLET
  PRIVATE yaml-cpp nlohmann_json::nlohmann_json)

add_executable(keyhole cli/main.cpp)
target_link_libraries(keyhole PRIVATE keyhole_core CLI11::CLI11 nlohmann_json::nlohmann_json)
