# The off-screen renderer: GL, assimp and libpng stay in this library.
if(KEYHOLE_HAVE_EGL)
  set(KEYHOLE_RENDER_BACKEND render/egl_backend.cpp)
else()
  set(KEYHOLE_RENDER_BACKEND render/null_backend.cpp)
endif()
add_library(keyhole_render STATIC
  render/renderer.cpp
  render/mesh.cpp
  render/png.cpp
  render/snapshot.cpp
  render/assets.cpp
  render/video.cpp
  ${KEYHOLE_RENDER_BACKEND}
)
target_include_directories(keyhole_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(keyhole_render PUBLIC Eigen3::Eigen PRIVATE assimp::assimp PNG::PNG)
if(KEYHOLE_HAVE_EGL)
  target_link_libraries(keyhole_render PRIVATE OpenGL::OpenGL OpenGL::EGL)
endif()
# built-in meshes; an installed binary finds them through $KEYHOLE_ASSET_DIR
target_compile_definitions(keyhole_render PRIVATE KEYHOLE_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")

# The physics alone: the scene as plain data and its defaults (no parser), the robot,
# the controllers, the orifices and the trials: what it takes to build a
# sim::WorldModel from an in-memory Scene and run it. Eigen, Bullet and threads only
# (tests/physics/ checks that nothing else comes with it).
find_package(Threads REQUIRED)
add_library(keyhole_physics STATIC
  core/schema.cpp
  core/text.cpp
  scene/scene.cpp
  scene/defaults.cpp
  scene/campaign.cpp
  robot/kinematics.cpp
  robot/apollo.cpp
  robot/export.cpp
  control/controller.cpp
  control/laws.cpp
  control/estimator.cpp
  control/fixed.cpp
  control/broyden.cpp
  control/rls.cpp
  control/kalman.cpp
  control/dynamic_broyden.cpp
  orifice/orifice.cpp
  orifice/jacobian.cpp
  orifice/fulcrum.cpp
  orifice/network.cpp
  orifice/contact.cpp
  orifice/network_static.cpp
  orifice/fem.cpp
  orifice/band.cpp
  fem/tet.cpp
  fem/linear.cpp
  target/target.cpp
  target/static.cpp
  target/path.cpp
  target/sine.cpp
  target/tissue.cpp
  sensor/sensor.cpp
  sensor/sampled.cpp
  sensor/quantized.cpp
  sim/model.cpp
  sim/trial.cpp
  sim/stages.cpp
  sim/observers.cpp
  sim/target.cpp
  sim/metrics.cpp
  sim/stats.cpp
  sim/sweep_table.cpp
  sim/run.cpp
  sim/units.cpp
)
add_library(keyhole::physics ALIAS keyhole_physics)
target_include_directories(keyhole_physics PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                                  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/keyhole>)
target_link_libraries(keyhole_physics PUBLIC Eigen3::Eigen PkgConfig::BULLET PRIVATE Threads::Threads)
# installed as keyhole::physics (find_package(keyhole); cmake/keyholeConfig.cmake.in)
set_target_properties(keyhole_physics PROPERTIES EXPORT_NAME physics)
install(TARGETS keyhole_physics EXPORT keyholeTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        COMPONENT dev)
# its headers: the layers it is built from, as the sources include them
# ("sim/trial.hpp"); the parser's headers stay out (they are keyhole_scene's)
foreach(layer core robot control orifice fem target sensor sim scene)
  install(DIRECTORY ${layer} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/keyhole COMPONENT dev
          FILES_MATCHING PATTERN "*.hpp" PATTERN "*.def")
endforeach()

# The scene parser (yaml-cpp inside; parse/parse.hpp, src/parse/) on top of the physics' scene
# data, without render/: what the scene fuzzer links. load_scene, with the mesh
# checks, is keyhole_core's (io/scene_file.cpp).
# Gmsh's meshes (the continuum tissue's): outside keyhole_physics, which stays Eigen and
# Bullet only
add_library(keyhole_meshing STATIC meshing/gmsh_mesh.cpp)
target_link_libraries(keyhole_meshing PUBLIC keyhole_physics PRIVATE Gmsh::Gmsh)

add_library(keyhole_scene STATIC
  parse/tree.cpp
  parse/parse.cpp
  parse/parse_values.cpp
  parse/parse_robot.cpp
  parse/parse_control.cpp
  parse/parse_render.cpp
  parse/resolved.cpp
)
target_link_libraries(keyhole_scene PUBLIC keyhole_physics PRIVATE yaml-cpp)

# The console's command parser alone (UTF-8 checks from the scene library): fuzzed too.
add_library(keyhole_console STATIC console/command.cpp)
target_link_libraries(keyhole_console PUBLIC keyhole_scene)
target_include_directories(keyhole_console PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# What keyhole merge reads from a shard folder (run.json, results/*.bin), without the
# rest of io/: what the merge fuzzer links.
add_library(keyhole_readers STATIC io/run_record.cpp io/results_file.cpp)
target_include_directories(keyhole_readers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(keyhole_readers PUBLIC keyhole_scene keyhole_physics
  PRIVATE nlohmann_json::nlohmann_json)

# version, git commit and build type, compiled in; regenerated at every build (the
# file changes only when they do)
set(KEYHOLE_VERSION_INFO ${CMAKE_BINARY_DIR}/generated/version_info.cpp)
add_custom_target(keyhole_version_info
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${KEYHOLE_VERSION_INFO}
          -DVERSION=${PROJECT_VERSION} -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
          -P ${PROJECT_SOURCE_DIR}/cmake/version_info.cmake
  BYPRODUCTS ${KEYHOLE_VERSION_INFO}
  COMMENT "keyhole: version info")

# The output folder (io/), plots (plot/), frames from trials (plot/scene_frame.cpp)
# and load_scene with the renderer's mesh checks (io/scene_file.cpp): the layers
# above the physics, the parser and the renderer.
add_library(keyhole_core STATIC
  io/scene_file.cpp
  plot/plot.cpp
  plot/plot_text.cpp
  plot/plot_trials.cpp
  plot/plot_campaign.cpp
  plot/sweep_plot.cpp
  plot/tracking_plot.cpp
  plot/scene_frame.cpp
  io/outputs.cpp
  io/execute.cpp
  io/output_dir.cpp
  io/build_info.cpp
  io/sha256.cpp
  io/record.cpp
  io/merge.cpp
  io/sweep.cpp
  ${KEYHOLE_VERSION_INFO}
)
# the network's kernels take square roots of sums of squares only: without errno the
# compiler can vectorise them (see lengths_and_reciprocals in network.cpp); and never
# a fused multiply-add, so its AVX2 and baseline builds give the same bits. The band
# solver's kernels (band.cpp) are cloned the same way and need the same flags.
# tests/CMakeLists.txt builds both once more without the clones (orifice.no_clones).
set(KEYHOLE_NETWORK_SOURCES orifice/network.cpp orifice/band.cpp orifice/network_static.cpp orifice/contact.cpp)
set(KEYHOLE_NETWORK_OPTIONS "")
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(KEYHOLE_NETWORK_OPTIONS "-fno-math-errno;-ffp-contract=off")
  set_source_files_properties(${KEYHOLE_NETWORK_SOURCES} PROPERTIES COMPILE_OPTIONS "${KEYHOLE_NETWORK_OPTIONS}")
endif()
list(TRANSFORM KEYHOLE_NETWORK_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
set(KEYHOLE_NETWORK_SOURCES ${KEYHOLE_NETWORK_SOURCES} PARENT_SCOPE)
set(KEYHOLE_NETWORK_OPTIONS ${KEYHOLE_NETWORK_OPTIONS} PARENT_SCOPE)
target_include_directories(keyhole_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(keyhole_core PUBLIC keyhole_physics keyhole_scene keyhole_readers keyhole_render
  PRIVATE keyhole_meshing nlohmann_json::nlohmann_json PkgConfig::CRYPTO)
add_dependencies(keyhole_core keyhole_version_info)

# The console's session (one trial driven by the command language) and its stdin
# transport: what `keyhole interactive` and `keyhole serve` share.
add_library(keyhole_session STATIC console/session.cpp console/stdin.cpp)
target_link_libraries(keyhole_session PUBLIC keyhole_core keyhole_console nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::CRYPTO)

# `keyhole serve`: the session behind HTTP + WebSocket (Boost.Beast, header-only),
# serving the page in web/
find_package(Boost 1.74 REQUIRED)
# A page's message parsed apart from the server (no Beast, no session): fuzzed too.
add_library(keyhole_serve_message STATIC serve/message.cpp)
target_link_libraries(keyhole_serve_message PUBLIC keyhole_console nlohmann_json::nlohmann_json)
add_library(keyhole_serve STATIC serve/server.cpp)
target_link_libraries(keyhole_serve PUBLIC keyhole_session PRIVATE keyhole_serve_message keyhole_view Boost::headers
  Threads::Threads)
target_compile_definitions(keyhole_serve PRIVATE KEYHOLE_WEB_DIR="${PROJECT_SOURCE_DIR}/web")

add_executable(keyhole cli/main.cpp cli/interactive.cpp)
target_link_libraries(keyhole PRIVATE keyhole_core keyhole_session keyhole_serve CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS keyhole RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

# The drawing data of `keyhole serve`'s page: the snapshot's frame as JSON.
add_library(keyhole_view STATIC serve/view.cpp)
target_include_directories(keyhole_view PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(keyhole_view PUBLIC keyhole_core)
