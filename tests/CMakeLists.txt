include(GoogleTest)

function(keyhole_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE keyhole_core GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE KEYHOLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

keyhole_test(test_scene scene/test_parse.cpp)
keyhole_test(test_reference scene/test_reference.cpp scene/test_validation.cpp)
keyhole_test(test_robot robot/test_kinematics.cpp robot/test_arm_step.cpp)
keyhole_test(test_fem fem/test_linear.cpp)
# Gmsh is real in its tests, so they run in the Release pass only (label release): the
# library is not built for the sanitizers, and keeps its own allocations at exit
add_executable(test_meshing meshing/test_gmsh.cpp)
target_link_libraries(test_meshing PRIVATE keyhole_meshing GTest::gtest_main)
gtest_discover_tests(test_meshing DISCOVERY_TIMEOUT 60 PROPERTIES LABELS release)
# the continuum on the user's .msh file (Gmsh reads it): the Release pass only
add_executable(test_fem_mesh orifice/test_fem_mesh.cpp)
target_link_libraries(test_fem_mesh PRIVATE keyhole_core keyhole_meshing GTest::gtest_main)
target_include_directories(test_fem_mesh PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(test_fem_mesh PRIVATE KEYHOLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_fem_mesh DISCOVERY_TIMEOUT 60 PROPERTIES LABELS release)
# the finite-element foam refined to 1.25 mm: a minute, the Release pass only
add_executable(test_fem_refinement orifice/test_fem_refinement.cpp)
target_link_libraries(test_fem_refinement PRIVATE keyhole_core GTest::gtest_main)
target_include_directories(test_fem_refinement PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
gtest_discover_tests(test_fem_refinement DISCOVERY_TIMEOUT 60 PROPERTIES LABELS release TIMEOUT 900)
keyhole_test(test_control core/test_schema.cpp control/test_controller.cpp control/test_estimators.cpp)
keyhole_test(test_sim sim/test_paper.cpp sim/test_trial.cpp sim/test_stages.cpp sim/test_log.cpp sim/test_sensors.cpp sim/test_tracking.cpp sim/test_external.cpp sim/test_limits.cpp sim/test_image.cpp sim/test_tissue_target.cpp sim/test_tracking_campaign.cpp)
keyhole_test(test_stats sim/test_stats.cpp)
keyhole_test(test_plot plot/test_plot.cpp)

# keyhole_physics alone: examples/physics_only/physics_only.cpp links nothing else; the test runs
# it (the convergence time keyhole run gives scenes/examples/minimal.yaml) and checks
# with ldd and the library's link closure, read here, that no parser, renderer or
# output library comes with it.
add_executable(physics_only ${PROJECT_SOURCE_DIR}/examples/physics_only/physics_only.cpp)
target_link_libraries(physics_only PRIVATE keyhole::physics)
set(_closure "")
set(_todo keyhole_physics)
while(_todo)
  list(POP_FRONT _todo _item)
  string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" _item "${_item}")
  if(_item IN_LIST _closure)
    continue()
  endif()
  list(APPEND _closure "${_item}")
  if(TARGET "${_item}")
    get_target_property(_libs "${_item}" INTERFACE_LINK_LIBRARIES)
    if(_libs)
      list(APPEND _todo ${_libs})
    endif()
  endif()
endwhile()
list(JOIN _closure "|" _closure)
add_test(NAME physics.only
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/physics/test_physics_only.sh $<TARGET_FILE:physics_only>
          "move_x: convergence_time 5.017000 s" "${_closure}")

# find_package(keyhole) from an installed tree (the Release pass: a consumer of the
# sanitized build would need the sanitizers' flags too)
if(NOT KEYHOLE_SANITIZE)
  add_test(NAME install.find_package
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/test_find_package.sh ${PROJECT_BINARY_DIR}
            ${PROJECT_SOURCE_DIR} "move_x: convergence_time 5.017000 s" ${CMAKE_CXX_COMPILER})
endif()

# every output of five shipped scenes byte-identical to tests/golden/outputs.sha256:
# what a refactoring must keep (scripts/check_outputs.sh --update after a change of
# results that is meant)
add_test(NAME outputs.identical
  COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check_outputs.sh $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR})

# docs/images made again and compared byte for byte (the Release pass: ~40 s)
add_test(NAME docs.images
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/docs/test_images.sh $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.images PROPERTIES LABELS release TIMEOUT 300)

add_test(NAME cli.end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli.sh $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR})

add_executable(test_no_alloc control/test_no_alloc.cpp)
target_link_libraries(test_no_alloc PRIVATE keyhole_core GTest::gtest_main)
gtest_discover_tests(test_no_alloc)

# off-screen rendering: the renderer, frames built from trials, the CLI
keyhole_test(test_render render/test_render.cpp render/test_scene_frame.cpp)
target_link_libraries(test_render PRIVATE keyhole_render PNG::PNG)
add_test(NAME cli.render
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_render_cli.sh $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR})
# trial videos through ffmpeg: frame count, size, rate; thread-count independence; clips
add_test(NAME cli.video
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_video.sh $<TARGET_FILE:keyhole>)

keyhole_test(test_orifice orifice/test_orifice.cpp orifice/test_band.cpp orifice/test_tangent.cpp orifice/test_kinds.cpp orifice/test_quasi_static.cpp)
target_include_directories(test_orifice PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

# The network's AVX2 and baseline clones give the same bits: a short foam run by the
# network as shipped and by a second build of its two sources with -DKEYHOLE_NO_CLONES
# (their objects come first on the link line, so keyhole_physics's are not pulled in);
# the driver is compiled once for both.
add_library(orifice_trial_main OBJECT orifice/trial_driver.cpp)
target_link_libraries(orifice_trial_main PRIVATE keyhole_core)
add_executable(orifice_trial $<TARGET_OBJECTS:orifice_trial_main>)
target_link_libraries(orifice_trial PRIVATE keyhole_core)
add_executable(orifice_trial_no_clones $<TARGET_OBJECTS:orifice_trial_main> ${KEYHOLE_NETWORK_SOURCES})
target_compile_definitions(orifice_trial_no_clones PRIVATE KEYHOLE_NO_CLONES)
target_compile_options(orifice_trial_no_clones PRIVATE ${KEYHOLE_NETWORK_OPTIONS})
target_link_libraries(orifice_trial_no_clones PRIVATE keyhole_core)
add_test(NAME orifice.no_clones
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/orifice/test_no_clones.sh $<TARGET_FILE:orifice_trial>
          $<TARGET_FILE:orifice_trial_no_clones> ${PROJECT_SOURCE_DIR})
set_tests_properties(orifice.no_clones PROPERTIES TIMEOUT 120)

# the console's session (the stdin console's and keyhole serve's one implementation)
keyhole_test(test_console console/test_session.cpp)
target_link_libraries(test_console PRIVATE keyhole_session)

add_test(NAME cli.interactive
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_interactive.sh $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR})

# --out safety, the crash-safe swap under injected faults, signals, the work caps
add_test(NAME cli.outputs
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_outputs.sh $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR} rest)
add_test(NAME cli.output_faults
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_outputs.sh $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR} faults)
add_test(NAME cli.hostile
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_hostile.sh $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR})

# run.json, scene.resolved.yaml, --version, --trial, --shard and keyhole merge
add_test(NAME cli.records
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_records.sh $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR} records)
add_test(NAME cli.shards
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_records.sh $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR} shards)
keyhole_test(test_records io/test_records.cpp)

# A real single-node Slurm (slurm-wlm, munge): the job array of scripts/slurm, its
# merge job, and the merged outputs against a local run. Release pass only
# (scripts/test.sh leaves slurm.* out of the sanitizer pass); skipped (77) where
# Slurm is not installed.
add_test(NAME slurm.array
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/test_slurm.sh $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR})
set_tests_properties(slurm.array PROPERTIES LABELS slurm SKIP_RETURN_CODE 77 TIMEOUT 240 RUN_SERIAL TRUE)

# `keyhole export` against MuJoCo (libmujoco-dev; its config also needs libqhull-dev's
# include folder) and urdfdom (liburdfdom-dev); each part is skipped without its library
keyhole_test(test_export robot/test_export.cpp)
find_package(mujoco QUIET)
if(TARGET mujoco::mujoco)
  get_target_property(_mujoco_includes mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
  set(_mujoco_ok ON)
  foreach(_dir IN LISTS _mujoco_includes)
    if(NOT EXISTS "${_dir}")
      set(_mujoco_ok OFF)
    endif()
  endforeach()
  if(_mujoco_ok)
    target_link_libraries(test_export PRIVATE mujoco::mujoco)
    target_compile_definitions(test_export PRIVATE KEYHOLE_TEST_MUJOCO)
  endif()
endif()
pkg_check_modules(URDFDOM QUIET IMPORTED_TARGET urdfdom)
if(URDFDOM_FOUND)
  target_link_libraries(test_export PRIVATE PkgConfig::URDFDOM)
  target_compile_definitions(test_export PRIVATE KEYHOLE_TEST_URDFDOM)
endif()

# The README example test: every fenced block of README.md run or checked, the
# dependency table against scripts/install-deps.sh, the main job's scenes
# the include graph of src/ against the layers of docs/architecture.md (known debts listed)
add_test(NAME architecture.layers
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/architecture/test_layers.py ${PROJECT_SOURCE_DIR})

add_test(NAME docs.readme
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs/test_readme.py $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR})

# The Python package (pytest from Debian's python3-pytest, Debian's interpreter): the
# API, the environment and the examples. Under the sanitizers the interpreter is not
# instrumented: the ASan runtime is preloaded (leak checks off: CPython keeps its
# objects to the end).
if(KEYHOLE_HAVE_PYTHON)
  set(KEYHOLE_PY_ENV "PYTHONPATH=${CMAKE_BINARY_DIR}/python" "KEYHOLE_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
      "KEYHOLE_BIN=$<TARGET_FILE:keyhole>" "PYTHONDONTWRITEBYTECODE=1")
  if(KEYHOLE_SANITIZE)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so OUTPUT_VARIABLE KEYHOLE_LIBASAN
                    OUTPUT_STRIP_TRAILING_WHITESPACE)
    # libstdc++ too: the interpreter is C, so without it ASan's __cxa_throw interceptor
    # finds no real __cxa_throw and the first C++ exception aborts
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so.6 OUTPUT_VARIABLE KEYHOLE_LIBSTDCXX
                    OUTPUT_STRIP_TRAILING_WHITESPACE)
    list(APPEND KEYHOLE_PY_ENV "LD_PRELOAD=${KEYHOLE_LIBASAN}:${KEYHOLE_LIBSTDCXX}"
         "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
  endif()
  foreach(t api env examples state)
    add_test(NAME python.${t}
      COMMAND ${KEYHOLE_PYTHON_EXE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_${t}.py)
    set_tests_properties(python.${t} PROPERTIES ENVIRONMENT "${KEYHOLE_PY_ENV}" LABELS python)
  endforeach()
  # examples/notebooks/quickstart.ipynb executed by Debian's Jupyter (Release pass)
  add_test(NAME python.notebook
    COMMAND ${KEYHOLE_PYTHON_EXE} ${CMAKE_CURRENT_SOURCE_DIR}/notebooks/test_notebook.py ${PROJECT_SOURCE_DIR})
  set_tests_properties(python.notebook PROPERTIES ENVIRONMENT "${KEYHOLE_PY_ENV}" LABELS "python;release")
  # the README's Python block runs the same way (under the sanitizers too)
  set_tests_properties(docs.readme PROPERTIES ENVIRONMENT "${KEYHOLE_PY_ENV}")
endif()

# the page's drawing data (serve/view.cpp) against the frames the snapshots draw
keyhole_test(test_view serve/test_view.cpp)
target_link_libraries(test_view PRIVATE keyhole_view nlohmann_json::nlohmann_json)
# the same data written to files, without the server (developing the page)
add_executable(keyhole_dump_view serve/dump_view.cpp)
target_link_libraries(keyhole_dump_view PRIVATE keyhole_view)

# keyhole serve over a real WebSocket client (Debian's python3-websockets, Debian's
# interpreter): token, Origin, hello/scene/state, convergence, malformed and 10 MB
# messages, watchers and control, SIGINT. The state rate over 5 s is a timing test:
# Release pass only (label release, which scripts/test.sh leaves out of the sanitizer
# pass), run alone.
add_test(NAME serve.protocol
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/serve/test_protocol.py $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR})
set_tests_properties(serve.protocol PROPERTIES TIMEOUT 180 ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
add_test(NAME serve.rate
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/serve/test_protocol.py $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR} rate)
set_tests_properties(serve.rate PROPERTIES LABELS release RUN_SERIAL TRUE TIMEOUT 60
  ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
# keyhole serve's bounds under hostile clients (raw sockets): a client that sends but
# never reads is dropped (1008) with the server's RSS within 64 MB of its start, a
# timing and memory test (Release pass only, run alone); under `ulimit -n 128`, 300 idle
# connections leave a request with the token answered; --host 0.0.0.0 takes the Origin
# of the address a connection reached.
add_test(NAME serve.slow_client
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/serve/test_limits.py $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR} slow)
set_tests_properties(serve.slow_client PROPERTIES LABELS release RUN_SERIAL TRUE TIMEOUT 90
  ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
add_test(NAME serve.descriptors
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/serve/test_limits.py $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR} descriptors)
add_test(NAME serve.origin_any_host
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/serve/test_limits.py $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR} origin)
set_tests_properties(serve.descriptors serve.origin_any_host PROPERTIES TIMEOUT 90
  ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")

# The page of `keyhole serve` in Debian's headless chromium (selenium, Debian's
# interpreter): the page drawing what the snapshot draws, a target set through the
# page, convergence shown on it, a screenshot that shows the arm. Release pass only
# (label release), run alone; skipped (77) without chromium.
add_test(NAME serve.browser
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/serve/test_browser.py $<TARGET_FILE:keyhole> ${PROJECT_SOURCE_DIR})
set_tests_properties(serve.browser PROPERTIES LABELS release SKIP_RETURN_CODE 77 TIMEOUT 240 RUN_SERIAL TRUE
  ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
