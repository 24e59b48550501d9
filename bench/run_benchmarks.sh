#!/usr/bin/env bash
# Builds keyhole_bench (Release, in build-bench) if needed, runs every benchmark five
# times and writes bench/results/<machine>.csv (Google Benchmark's aggregates) and
# bench/results/<machine>.md (a table with the naive-vs-real speed-ups and, per row
# where one applies, the performance target it is held to and whether it is met,
# then a summary of every target).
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

load_after="$(cut -d' ' -f1-3 /proc/loadavg)"
cpu="$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -n 1)"
cores="$(nproc)"
compiler="$(sed -n 's/^CMAKE_CXX_COMPILER:[A-Z]*=//p' "$build/CMakeCache.txt")"
compiler_version="$("$compiler" --version | head -n 1)"

/usr/bin/python3 - "$csv" "$md" "$machine" "$cpu" "$cores" "$load" "$compiler_version" "$load_after" <<'PY'
import csv
import datetime
import sys

csv_path, md_path, machine, cpu, cores, load, compiler, load_after = sys.argv[1:9]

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
        if name not in [e[0] for e in errors]:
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

def fmt_ns(ns):
    for unit, scale in (("ns", 1.0), ("µs", 1e3), ("ms", 1e6), ("s", 1e9)):
        if ns < 1000 * scale or unit == "s":
            v = ns / scale
            return f"{v:.3g} {unit}" if v < 100 else f"{v:.0f} {unit}"

def fmt_time(value, unit):
    if value is None:
        return ""
    return fmt_ns(to_ns(value, unit))

def display(base):
    # BM_campaign/threads:2/real_time -> BM_campaign/threads:2 (and /process_time)
    for suffix in ("/real_time", "/process_time"):
        if base.endswith(suffix):
            base = base[: -len(suffix)]
    return base

by_display = {display(b): b for b in order}

median_ns = {}   # CPU time
wall_ns = {}
for base, s in stats.items():
    m = s.get("median")
    if m and num(m["real_time"]) is not None:
        # CPU time: the pairs are single-threaded, and CPU time leaves out the time the
        # process was preempted, so a busy machine distorts the ratio less
        median_ns[base] = to_ns(num(m["cpu_time"]), m["time_unit"])
        wall_ns[base] = to_ns(num(m["real_time"]), m["time_unit"])

def counter(name, key):
    base = by_display.get(name)
    m = stats.get(base, {}).get("median") if base else None
    return num(m.get(key)) if m else None

def cpu_of(name):
    base = by_display.get(name)
    return median_ns.get(base) if base else None

def speedup(base):
    head, sep, tail = base.partition("/")
    candidate = head + "_naive" + sep + tail
    if candidate in median_ns and base in median_ns:
        return median_ns[candidate] / median_ns[base]
    return None

def verdict(ok):
    return "**met**" if ok else "**missed**"

# ---- the performance targets: per row (where one applies) and a summary -------
row_target = {}   # display name -> text
summary = []      # (target, measured, verdict)

# 1. adaptive control step with an update: <= 50 ns and >= 5x faster than naive
name = "BM_control_adaptive_update"
t, sp = cpu_of(name), speedup(by_display.get(name, ""))
goal = "adaptive control step with an update ≤ 50 ns, ≥ 5× faster than naive"
if t is not None and sp is not None:
    ok = t <= 50.0 and sp >= 5.0
    row_target[name] = f"≤ 50 ns, ≥ 5× naive: {verdict(ok)}"
    summary.append((goal, f"{fmt_ns(t)} CPU, {sp:.1f}× naive", verdict(ok)))
else:
    summary.append((goal, "not measured", "—"))

# 2. the jacobian scene's whole step <= 1.3x Bullet's bare step
bare = cpu_of("BM_bullet_step_actuate")
goal = "`jacobian` scene's whole step ≤ 1.3× Bullet's bare step (`BM_bullet_step_actuate`)"
jac = [display(b) for b in order if display(b).startswith("BM_sim_step_jacobian")]
if bare is not None and jac:
    worst = None
    for name in jac:
        ratio = cpu_of(name) / bare
        ok = ratio <= 1.3
        row_target[name] = f"≤ 1.3× bare Bullet: {ratio:.2f}× {verdict(ok)}"
        worst = ratio if worst is None else max(worst, ratio)
    parts = ", ".join(f"{n[len('BM_sim_step_jacobian'):].lstrip('_') or 'dt 1 ms'} "
                      f"{cpu_of(n) / bare:.2f}×" for n in jac)
    summary.append((goal, f"{parts} (bare {fmt_ns(bare)} CPU)", verdict(worst <= 1.3)))
else:
    summary.append((goal, "not measured", "—"))

# 3. the foam scene >= 100x real time on one core (CPU time of the single thread)
name = "BM_sim_step_foam"
t = cpu_of(name)
goal = "`foam` scene ≥ 100× real time on one core"
if t is not None:
    rtf_cpu = 1e-3 / (t * 1e-9)
    ok = rtf_cpu >= 100.0
    row_target[name] = f"≥ 100× real time: {rtf_cpu:.0f}× (CPU) {verdict(ok)}"
    wall = counter(name, "rtf")
    wall_txt = f", {wall:.0f}× by wall clock" if wall is not None else ""
    summary.append((goal, f"{rtf_cpu:.0f}× per CPU second{wall_txt}", verdict(ok)))
else:
    summary.append((goal, "not measured", "—"))

# 4. spring network <= 10 ns per spring per step, linear in the node count
nets = [display(b) for b in order if display(b).startswith("BM_network_step/")]
goal = "spring network ≤ 10 ns per spring per step, linear in node count (ns/spring at 10000 / at 100 nodes ≤ 1.5)"
if nets:
    worst = None
    for name in nets:
        v = counter(name, "ns_per_spring")
        if v is None:
            continue
        row_target[name] = f"≤ 10 ns/spring: {verdict(v <= 10.0)}"
        worst = v if worst is None else max(worst, v)
    lo, hi = counter("BM_network_step/100", "ns_per_spring"), counter("BM_network_step/10000", "ns_per_spring")
    lin_txt, lin_ok = "", True
    if lo and hi:
        ratio = hi / lo
        lin_ok = ratio <= 1.5
        lin_txt = f"; 10000/100 nodes: {ratio:.2f}"
        row_target["BM_network_step/10000"] += f"; linear (÷ 100 nodes ≤ 1.5): {ratio:.2f} {verdict(lin_ok)}"
    summary.append((goal, f"worst {worst:.1f} ns/spring{lin_txt}", verdict(worst <= 10.0 and lin_ok)))
else:
    summary.append((goal, "not measured", "—"))

# 5. the experiment's campaign >= 1.8x faster on 2 threads than on 1
goal = "the experiment ≥ 1.8× faster on 2 threads than 1 (`BM_campaign_foam`, 8 foam trials standing in for the 40)"
one, two = counter("BM_campaign_foam/threads:1", "trials_per_s"), counter("BM_campaign_foam/threads:2", "trials_per_s")
if one and two:
    ratio = two / one
    ok = ratio >= 1.8
    row_target["BM_campaign_foam/threads:2"] = f"≥ 1.8× 1 thread: {ratio:.2f}× {verdict(ok)}"
    b2 = by_display.get("BM_campaign_foam/threads:2")
    m2 = stats[b2]["median"]
    busy, v = "", verdict(ok)
    if "/process_time" in b2 and num(m2["real_time"]):
        busy_cores = num(m2["cpu_time"]) / num(m2["real_time"])
        busy = f" ({busy_cores:.2f} cores busy on 2 threads)"
        if not ok and busy_cores < 1.8:
            v += " (the machine gave the process fewer than 1.8 cores: rerun on a quiet machine)"
    summary.append((goal, f"{one:.2f} → {two:.2f} trials/s, {ratio:.2f}×{busy}", v))
else:
    summary.append((goal, "not measured", "—"))

# 6. a 640x480 snapshot <= 25 ms (render + PNG, wall clock: llvmpipe draws on threads)
name = "BM_snapshot_640x480"
base = by_display.get(name)
goal = "a 640×480 snapshot (render + PNG) ≤ 25 ms"
if base in wall_ns:
    t = wall_ns[base]
    ok = t <= 25e6
    row_target[name] = f"≤ 25 ms: {verdict(ok)}"
    summary.append((goal, f"{fmt_ns(t)} wall", verdict(ok)))
else:
    why = next((msg for n, msg in errors if n.startswith(name)), "not built (no keyhole_render target)")
    summary.append((goal, f"not measured: {why}", "—"))

out = []
now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
out.append(f"# keyhole benchmarks: {machine}")
out.append("")
out.append(f"- machine: `{machine}`, {cpu}, {cores} cores")
out.append(f"- date: {now}; load average before the run: {load}, after: {load_after}")
out.append(f"- build: Release, {compiler}")
out.append("- 5 repetitions each; median of the repetitions, CV = their coefficient of variation")
out.append("- speed-up: median CPU time of the `naive` (dynamic-size Eigen) version / median CPU time of the real one")
out.append("- median time is wall clock; CPU time is the benchmark thread's, except for `BM_campaign_foam` "
           "(the whole process: CPU / wall = cores kept busy); for `BM_campaign` it is the main thread's only")
out.append("- rtf: simulated seconds per second, per wall-clock second where marked (wall), else per CPU second; "
           "trials/s: wall clock (`UseRealTime`)")
out.append("- targets: CPU time for single-threaded steps (one core), wall clock for the campaign and the snapshot")
out.append("")
out.append("| benchmark | median time | CPU time | CV | rate | speed-up vs naive | target |")
out.append("|---|---:|---:|---:|---:|---:|---|")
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
        clock = "wall" if base.endswith("/real_time") else "CPU"
        rate.append(f"rtf {num(m['rtf']):.1f} ({clock})")
    free = cpu_of("BM_bullet_step_free_wrist")
    if free and display(base) in ("BM_sim_step_fulcrum", "BM_sim_step_foam", "BM_sim_step_rectal"):
        rate.append(f"{median_ns[base] / free:.2f}× bare Bullet, wrist free")
    if num(m.get("trials_per_s")) is not None:
        rate.append(f"{num(m['trials_per_s']):.2f} trials/s")
        if "/process_time" in base and num(m["real_time"]):
            rate.append(f"{num(m['cpu_time']) / num(m['real_time']):.2f} cores busy")
    if num(m.get("nodes")) is not None:
        rate.append(f"{num(m['nodes']):.0f} nodes, {num(m['springs']):.0f} springs")
    if num(m.get("ns_per_spring")) is not None:
        rate.append(f"{num(m['ns_per_spring']):.2f} ns/spring")
    if num(m.get("render_ms")) is not None:
        rate.append(f"render {num(m['render_ms']):.1f} ms + PNG {num(m['png_ms']):.1f} ms")
    if num(m.get("items_per_second")) is not None:
        rate.append(f"{num(m['items_per_second']):.3g} items/s")
    sp = speedup(base)
    sp_txt = f"**{sp:.1f}×**" if sp is not None else ""
    out.append(
        f"| `{display(base)}` | {fmt_time(num(m['real_time']), unit)} | "
        f"{fmt_time(num(m['cpu_time']), unit)} | {cv_txt} | {', '.join(rate)} | {sp_txt} | "
        f"{row_target.get(display(base), '')} |"
    )
out.append("")
out.append("## Targets")
out.append("")
out.append("| target | measured | verdict |")
out.append("|---|---|---|")
for goal, measured, v in summary:
    out.append(f"| {goal} | {measured} | {v} |")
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
