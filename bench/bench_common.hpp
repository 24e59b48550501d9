// Shared by the benchmark files of keyhole_bench.
#pragma once

#include <benchmark/benchmark.h>

#include <string>

#include "sim/model.hpp"

namespace keyhole::bench {

// Marks the benchmark failed with a reason (bench_control.cpp).
void fail(benchmark::State& state, const std::string& why);

// Runs every trial of `model` per iteration on state.range(0) threads and reports
// trials per second; a diverged trial fails the benchmark (bench_sim.cpp).
void campaign_throughput(benchmark::State& state, const sim::WorldModel& model);

}  // namespace keyhole::bench
