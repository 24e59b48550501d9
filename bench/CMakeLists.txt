# keyhole_bench: Google Benchmark programs (own main in bench_control.cpp).
# bench_mujoco.cpp and bench_render.cpp are optional: built where their dependency is.
file(GLOB KEYHOLE_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM KEYHOLE_BENCH_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/bench_mujoco.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/bench_render.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/bench_python.cpp)
add_executable(keyhole_bench ${KEYHOLE_BENCH_SOURCES})
target_link_libraries(keyhole_bench PRIVATE keyhole_core keyhole_view benchmark::benchmark)

# The Python package's overhead (BM_python_*): an embedded interpreter imports the
# package from the build tree.
if(KEYHOLE_HAVE_PYTHON)
  message(STATUS "keyhole: BM_python_* are built")
  target_sources(keyhole_bench PRIVATE bench_python.cpp)
  target_link_libraries(keyhole_bench PRIVATE pybind11::embed)
  target_compile_definitions(keyhole_bench PRIVATE KEYHOLE_PYTHON_DIR="${CMAKE_BINARY_DIR}/python"
                             KEYHOLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(keyhole_bench keyhole_python)
endif()

# MuJoCo (Debian's libmujoco-dev, 2.2.2) as a peer to Bullet. Its CMake config needs
# OpenGL (find_dependency) and names /usr/include/libqhull_r/ as an include folder,
# which only libqhull-dev provides: without it the target would fail at generation,
# so it is used only when every include folder it names exists.
find_package(mujoco QUIET)
set(KEYHOLE_BENCH_MUJOCO OFF)
if(TARGET mujoco::mujoco)
  get_target_property(_mujoco_includes mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
  set(KEYHOLE_BENCH_MUJOCO ON)
  foreach(_dir IN LISTS _mujoco_includes)
    if(NOT EXISTS "${_dir}")
      message(STATUS "MuJoCo found but ${_dir} is missing (libqhull-dev): BM_mujoco_step is not built")
      set(KEYHOLE_BENCH_MUJOCO OFF)
    endif()
  endforeach()
endif()
if(KEYHOLE_BENCH_MUJOCO)
  message(STATUS "MuJoCo ${mujoco_VERSION}: BM_mujoco_step is built")
  target_sources(keyhole_bench PRIVATE bench_mujoco.cpp)
  target_link_libraries(keyhole_bench PRIVATE mujoco::mujoco)
  target_compile_definitions(keyhole_bench PRIVATE KEYHOLE_BENCH_MUJOCO)
else()
  message(STATUS "MuJoCo not found (libmujoco-dev libqhull-dev): BM_mujoco_step is not built")
endif()

# The off-screen renderer, where its library target exists.
if(TARGET keyhole_render)
  message(STATUS "keyhole_render: BM_snapshot_640x480 is built")
  target_sources(keyhole_bench PRIVATE bench_render.cpp)
  target_link_libraries(keyhole_bench PRIVATE keyhole_render)
  target_compile_definitions(keyhole_bench PRIVATE KEYHOLE_BENCH_RENDER)
else()
  message(STATUS "no keyhole_render target: BM_snapshot_640x480 is not built")
endif()

if(BUILD_TESTING)
  # Every benchmark for one iteration (1.7.1 takes min_time as seconds; the first
  # batch of one iteration already exceeds it), plus the self checks that main()
  # runs first (naive vs real, MuJoCo vs robot::forward): the program exits non-zero
  # on any disagreement.
  add_test(NAME bench.smoke
    COMMAND keyhole_bench --benchmark_min_time=0.000000001 --benchmark_repetitions=1)
  # (BM_merge_1000 writes and removes about 4000 files: slow on a shared disk)
  set_tests_properties(bench.smoke PROPERTIES TIMEOUT 180)
endif()
