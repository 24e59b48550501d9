# A program on keyhole's physics alone, built against an installed keyhole:
#   cmake --install build --component dev --prefix ~/keyhole
#   cmake -S examples/physics_only -B /tmp/physics_only -DCMAKE_PREFIX_PATH=~/keyhole
#   cmake --build /tmp/physics_only && /tmp/physics_only/physics_only
cmake_minimum_required(VERSION 3.25)
project(physics_only LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(keyhole 0.1 REQUIRED)
add_executable(physics_only physics_only.cpp)
target_link_libraries(physics_only PRIVATE keyhole::physics)
