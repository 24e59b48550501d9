cmake_minimum_required(VERSION 3.25)
project(keyhole VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(KEYHOLE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(KEYHOLE_BENCH "Build the benchmarks" ON)
# libFuzzer harnesses of the scene parser and the console's command parser
# (tests/fuzz): clang only; build just their targets (fuzz_scene, fuzz_console).
option(KEYHOLE_FUZZ "Build the libFuzzer harnesses (clang, ASan + UBSan)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

if(KEYHOLE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(KEYHOLE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "KEYHOLE_FUZZ=ON needs clang (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  # every library is instrumented for coverage; the harnesses link libFuzzer's main
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
# Bullet in double precision: the pkg-config file brings -DBT_USE_DOUBLE_PRECISION
# together with the matching *-float64 libraries (plain find_package(Bullet) would
# silently pick the float build).
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
# the arm's direct step repeats what Bullet 3.24's world step does to a multibody
# (src/robot/apollo.cpp); another Bullet may do more: ArmStep.* (tests/robot/) says so
if(NOT BULLET_VERSION VERSION_EQUAL 3.24)
  message(WARNING "Bullet ${BULLET_VERSION}: the arm's direct step was written against Bullet 3.24's "
                  "world step; the test ArmStep.DirectStepIsTheWorldsStepForEveryShippedScene checks it still is")
endif()
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# SHA-256 of the output files (run.json)
pkg_check_modules(CRYPTO REQUIRED IMPORTED_TARGET libcrypto)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
# Gmsh's C++ API (cmake/FindGmsh.cmake: Debian's package has no config file)
find_package(Gmsh REQUIRED)
# Off-screen rendering (see docs/pictures.md): meshes through assimp, PNG through libpng, and
# EGL + OpenGL (glvnd) when present; without them the null backend is built and
# scenes with `render:` fail with a clear message.
find_package(assimp REQUIRED)
find_package(PNG REQUIRED)
option(KEYHOLE_WITH_EGL "Build the EGL renderer when EGL and OpenGL are found" ON)
set(KEYHOLE_HAVE_EGL OFF)
if(KEYHOLE_WITH_EGL)
  find_package(OpenGL COMPONENTS OpenGL EGL)
  if(OpenGL_OpenGL_FOUND AND OpenGL_EGL_FOUND)
    set(KEYHOLE_HAVE_EGL ON)
  endif()
endif()
message(STATUS "keyhole: EGL renderer: ${KEYHOLE_HAVE_EGL}")

add_compile_options(-Wall -Wextra -Wpedantic)
# the static libraries also go into the Python extension (a shared object)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

include(GNUInstallDirs)
add_subdirectory(src)

# find_package(keyhole): the physics library, its headers and this package's config
# (`cmake --install build --component dev --prefix PREFIX`; examples/physics_only
# builds against it, tests/install/ checks that)
include(CMakePackageConfigHelpers)
set(KEYHOLE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/keyhole)
install(EXPORT keyholeTargets NAMESPACE keyhole:: DESTINATION ${KEYHOLE_CMAKE_DIR} COMPONENT dev)
configure_package_config_file(cmake/keyholeConfig.cmake.in ${PROJECT_BINARY_DIR}/keyholeConfig.cmake
                              INSTALL_DESTINATION ${KEYHOLE_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/keyholeConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/keyholeConfig.cmake ${PROJECT_BINARY_DIR}/keyholeConfigVersion.cmake
        DESTINATION ${KEYHOLE_CMAKE_DIR} COMPONENT dev)
# and for pkg-config: `pkg-config --cflags --libs keyhole-physics`
# (relocatable: the prefix found from the .pc file's own folder)
file(RELATIVE_PATH KEYHOLE_PC_TO_PREFIX /p/${CMAKE_INSTALL_LIBDIR}/pkgconfig /p)
configure_file(cmake/keyhole-physics.pc.in ${PROJECT_BINARY_DIR}/keyhole-physics.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/keyhole-physics.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT dev)

# What an installed keyhole reads (render::data_dir finds share/keyhole from the
# program's or the Python module's place): the meshes, the page, the shipped scenes;
# the documentation beside them
install(DIRECTORY assets/ DESTINATION ${CMAKE_INSTALL_DATADIR}/keyhole/assets COMPONENT runtime
        PATTERN "__pycache__" EXCLUDE PATTERN "*.pyc" EXCLUDE)
install(DIRECTORY web/ DESTINATION ${CMAKE_INSTALL_DATADIR}/keyhole/web COMPONENT runtime)
install(DIRECTORY scenes/ DESTINATION ${CMAKE_INSTALL_DATADIR}/keyhole/scenes COMPONENT runtime)
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs COMPONENT runtime)

option(KEYHOLE_PYTHON_PACKAGE "Build the Python package when pybind11 and Python are found" ON)
set(KEYHOLE_HAVE_PYTHON OFF)
if(KEYHOLE_PYTHON_PACKAGE AND NOT KEYHOLE_FUZZ)
  add_subdirectory(python)
endif()
if(KEYHOLE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

include(CTest)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

if(KEYHOLE_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    message(STATUS "Google Benchmark not found: keyhole_bench is not built")
  endif()
endif()

# The Debian package (`cmake --build build --target package`: build/keyhole_VERSION_amd64.deb):
# everything above, installed under /usr; the shared libraries' packages found by
# dpkg-shlibdeps, the programs keyhole runs (gnuplot, ffmpeg), the Mesa drivers that
# its off-screen rendering needs, numpy and three.js named here. scripts/test_deb.sh
# installs it with apt-get, uses it and removes it (the Release pass of the tests).
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME keyhole)
set(CPACK_PACKAGE_VENDOR "keyhole")
set(CPACK_PACKAGE_CONTACT "keyhole developers <keyhole@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Simulator of robotic keyhole surgery: a free-wrist robot, its controllers and the orifice's tissue")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS
    "python3-numpy, gnuplot-nox | gnuplot, ffmpeg, libegl-mesa0, libgl1-mesa-dri, libjs-three")
if(KEYHOLE_HAVE_PYTHON)
  # the Python module is built for one interpreter version (its ABI tag)
  math(EXPR _next "${KEYHOLE_PYTHON_ABI_MINOR} + 1")
  string(PREPEND CPACK_DEBIAN_PACKAGE_DEPENDS
         "python3 (>= ${KEYHOLE_PYTHON_ABI}~), python3 (<< ${KEYHOLE_PYTHON_ABI_MAJOR}.${_next}), ")
else()
  string(PREPEND CPACK_DEBIAN_PACKAGE_DEPENDS "python3, ")
endif()
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "libbullet-dev, libeigen3-dev")
include(CPack)
