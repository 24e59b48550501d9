# libFuzzer harnesses: each links only the library it fuzzes.
add_executable(fuzz_scene fuzz_scene.cpp)
target_link_libraries(fuzz_scene PRIVATE keyhole_scene)
target_link_options(fuzz_scene PRIVATE -fsanitize=fuzzer)

add_executable(fuzz_console fuzz_console.cpp)
target_link_libraries(fuzz_console PRIVATE keyhole_console)
target_link_options(fuzz_console PRIVATE -fsanitize=fuzzer)

add_executable(fuzz_merge fuzz_merge.cpp)
target_link_libraries(fuzz_merge PRIVATE keyhole_readers)
target_link_options(fuzz_merge PRIVATE -fsanitize=fuzzer)

add_executable(fuzz_ws fuzz_ws.cpp)
target_link_libraries(fuzz_ws PRIVATE keyhole_serve_message)
target_link_options(fuzz_ws PRIVATE -fsanitize=fuzzer)
