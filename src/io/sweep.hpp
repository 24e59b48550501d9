// A sweep's table written out: sweep.csv, sweep.json (the table itself is
// sim/sweep_table.hpp's).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "sim/sweep_table.hpp"

namespace keyhole::io {

using sim::SweepCell;
using sim::SweepRow;
using sim::SweepTable;
using sim::sweep_metric;
using sim::sweep_table;

std::string sweep_csv(const SweepTable& t);
std::string sweep_json(const SweepTable& t);

}  // namespace keyhole::io
