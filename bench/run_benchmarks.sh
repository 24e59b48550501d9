#!/usr/bin/env bash
# Builds keyhole_bench (Release, in build-bench) if needed, runs every benchmark five
# times and writes bench/results/<machine>.csv (Google Benchmark's aggregates) and
# bench/results/<machine>.md (a table with the naive-vs-real speed-ups).
#
#   bench/run_benchmarks.sh [MACHINE] [extra keyhole_bench flags...]
#
# MACHINE defaults to $(hostname). KEYHOLE_BENCH_BUILD overrides the build folder.
# Timings are only as good as the machine is quiet: run it with nothing else busy.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
machine="${1:-$(hostname)}"
[ $# -gt 0 ] && shift
build="${KEYHOLE_BENCH_BUILD:-$root/build-bench}"

build_type=""
if [ -f "$build/CMakeCache.txt" ]; then
  build_type="$(sed -n 's/^CMAKE_BUILD_TYPE:[A-Z]*=//p' "$build/CMakeCache.txt")"
fi
if [ ! -f "$build/build.ninja" ] || [ "$build_type" != "Release" ]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DKEYHOLE_BENCH=ON
fi
ninja -C "$build" keyhole_bench

results="$root/bench/results"
mkdir -p "$results"
csv="$results/$machine.csv"
md="$results/$machine.md"
load="$(cut -d' ' -f1-3 /proc/loadavg)"

"$build/bench/keyhole_bench" \
  --benchmark_out="$csv" --benchmark_out_format=csv \
  --benchmark_repetitions=5 --benchmark_report_aggregates_only=true "$@"

cpu="$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -n 1)"
cores="$(nproc)"
compiler="$(sed -n 's/^CMAKE_CXX_COMPILER:[A-Z]*=//p' "$build/CMakeCache.txt")"
compiler_version="$("$compiler" --version | head -n 1)"

/usr/bin/python3 - "$csv" "$md" "$machine" "$cpu" "$cores" "$load" "$compiler_version" <<'PY'
import csv
import datetime
import sys

csv_path, md_path, machine, cpu, cores, load, compiler = sys.argv[1:8]

with open(csv_path, newline="") as f:
    lines = f.read().splitlines()
# Skip anything before the header (Google Benchmark's own CSV writes a preamble).
start = next(i for i, l in enumerate(lines) if l.startswith("name,"))
rows = list(csv.DictReader(lines[start:]))

def num(s):
    try:
        return float(s)
    except (TypeError, ValueError):
        return None

stats = {}   # benchmark -> {"median": row, "cv": row}
order = []
errors = []
for r in rows:
    name = r["name"]
    if r.get("error_occurred") == "true":
        errors.append((name, r.get("error_message", "")))
        continue
    for agg in ("median", "cv"):
        suffix = "_" + agg
        if name.endswith(suffix):
            base = name[: -len(suffix)]
            if base not in stats:
                stats[base] = {}
                order.append(base)
            stats[base][agg] = r

def to_ns(value, unit):
    return value * {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}[unit]

def fmt_time(value, unit):
    if value is None:
        return ""
    if value >= 1000 and unit != "s":
        value, unit = value / 1000, {"ns": "us", "us": "ms", "ms": "s"}[unit]
    unit = unit.replace("us", "µs")
    return f"{value:.3g} {unit}" if value < 100 else f"{value:.0f} {unit}"

def display(base):
    # BM_campaign/threads:2/real_time -> BM_campaign/threads:2
    return base[: -len("/real_time")] if base.endswith("/real_time") else base

def real_name(naive):
    # BM_x_naive[/args] -> BM_x[/args]
    head, sep, tail = naive.partition("/")
    return head[: -len("_naive")] + sep + tail if head.endswith("_naive") else None

median_ns = {}
for base, s in stats.items():
    m = s.get("median")
    if m and num(m["real_time"]) is not None:
        # CPU time: the pairs are single-threaded, and CPU time leaves out the time the
        # process was preempted, so a busy machine distorts the ratio less
        median_ns[base] = to_ns(num(m["cpu_time"]), m["time_unit"])

out = []
now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
out.append(f"# keyhole benchmarks: {machine}")
out.append("")
out.append(f"- machine: `{machine}`, {cpu}, {cores} cores")
out.append(f"- date: {now}; load average before the run: {load}")
out.append(f"- build: Release, {compiler}")
out.append("- 5 repetitions each; median of the repetitions, CV = their coefficient of variation")
out.append("- speed-up: median CPU time of the `naive` (dynamic-size Eigen) version / median CPU time of the real one")
out.append("- median time is wall clock; for the multi-threaded campaign the CPU column is the main thread's only")
out.append("- rtf: simulated seconds per CPU second (real-time factor); trials/s: wall clock (`UseRealTime`)")
out.append("")
out.append("| benchmark | median time | CPU time | CV | rate | speed-up vs naive |")
out.append("|---|---:|---:|---:|---:|---:|")
for base in order:
    s = stats[base]
    m = s.get("median")
    if not m:
        continue
    unit = m["time_unit"]
    cv = s.get("cv")
    cv_txt = f"{num(cv['real_time']):.1f} %" if cv and num(cv["real_time"]) is not None else ""
    rate = []
    if num(m.get("rtf")) is not None:
        rate.append(f"rtf {num(m['rtf']):.1f}")
    if num(m.get("trials_per_s")) is not None:
        rate.append(f"{num(m['trials_per_s']):.1f} trials/s")
    if num(m.get("items_per_second")) is not None:
        rate.append(f"{num(m['items_per_second']):.3g} items/s")
    speedup = ""
    head, sep, tail = base.partition("/")
    candidate = head + "_naive" + sep + tail
    if candidate in median_ns and base in median_ns:
        speedup = f"**{median_ns[candidate] / median_ns[base]:.1f}×**"
    out.append(
        f"| `{display(base)}` | {fmt_time(num(m['real_time']), unit)} | "
        f"{fmt_time(num(m['cpu_time']), unit)} | {cv_txt} | {', '.join(rate)} | {speedup} |"
    )
if errors:
    out.append("")
    out.append("Errors:")
    for name, msg in errors:
        out.append(f"- `{name}`: {msg}")
out.append("")
with open(md_path, "w") as f:
    f.write("\n".join(out))
print("\n".join(out))
PY
echo "wrote $csv and $md"
