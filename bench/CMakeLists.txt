# keyhole_bench: Google Benchmark programs of SPEC §11 (own main in bench_control.cpp).
file(GLOB KEYHOLE_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(keyhole_bench ${KEYHOLE_BENCH_SOURCES})
target_link_libraries(keyhole_bench PRIVATE keyhole_core benchmark::benchmark)

if(BUILD_TESTING)
  # Every benchmark for one iteration (1.7.1 takes min_time as seconds; the first
  # batch of one iteration already exceeds it), plus the naive-vs-real self check
  # that main() runs first: the program exits non-zero on any disagreement.
  add_test(NAME bench.smoke
    COMMAND keyhole_bench --benchmark_min_time=0.000000001 --benchmark_repetitions=1)
  set_tests_properties(bench.smoke PROPERTIES TIMEOUT 60)
endif()
