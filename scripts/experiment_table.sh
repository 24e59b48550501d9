#!/bin/bash
# Runs the paper's experiment (scenes/paper/experiment.yaml) once per variant below,
# each variant a set of `--set PATH=VALUE` overrides, and prints a Markdown table of
# the campaign's median convergence times at 0.5, 1 and 2 mm (tip / adaptive) and
# the tip/adaptive median ratio with its 95 % paired bootstrap interval, read from each
# run's summary.json (see docs/experiment.md).
#
#   scripts/experiment_table.sh [OUT_DIR]      (default: out/experiment_table)
#
# Environment: KEYHOLE (default build/src/keyhole), THREADS (default all cores),
# SCENE (default scenes/paper/experiment.yaml).
set -euo pipefail
cd "$(dirname "$0")/.."

# ---- the variants: "label|override override ..." (edit freely; "" = the scene as is)
VARIANTS=(
  "as shipped (friction 0.1, Ĵ0 = diag(-1.2, 1, -1.2), α 0.5)|"
  "friction 0|orifice.network.friction=0"
  "friction 0.3|orifice.network.friction=0.3"
  "Ĵ0 = diag(-3, 1, -3)|controller.J_hat0=[[-3,0,0],[0,1,0],[0,0,-3]]"
  "α 0.2|controller.broyden.alpha=0.2"
  "α 1.0|controller.broyden.alpha=1.0"
  "kp, ki doubled (120, 40)|controller.kp=120 controller.ki=40"
)

KEYHOLE=${KEYHOLE:-build/src/keyhole}
SCENE=${SCENE:-scenes/paper/experiment.yaml}
OUT=${1:-out/experiment_table}
THREADS=${THREADS:-$(nproc)}
[ -x "$KEYHOLE" ] || { echo "experiment_table: no $KEYHOLE (build first)" >&2; exit 1; }
command -v python3 >/dev/null || { echo "experiment_table: python3 is needed" >&2; exit 1; }
mkdir -p "$OUT"

summaries=()
for i in "${!VARIANTS[@]}"; do
  label=${VARIANTS[$i]%%|*}
  sets=${VARIANTS[$i]#*|}
  args=()
  for s in $sets; do args+=(--set "$s"); done
  dir="$OUT/variant_$i"
  echo "experiment_table: [$((i + 1))/${#VARIANTS[@]}] $label" >&2
  "$KEYHOLE" run "$SCENE" --out "$dir" --threads "$THREADS" ${args[@]+"${args[@]}"} >"$dir.log"
  summaries+=("$label" "$dir/summary.json")
done

python3 - "${summaries[@]}" <<'EOF'
import json, sys

def median(c):
    if c["median_censored"]:
        return "> %.3g" % c["median_lower_bound_s"]
    return "-" if c["median_s"] is None else "%.3g" % c["median_s"]

def ratio(t):
    if t.get("median_ratio") is not None:
        r = "%.2f" % t["median_ratio"]
    elif t.get("median_ratio_lower_bound") is not None:
        r = "> %.2f" % t["median_ratio_lower_bound"]
    else:
        r = "n/a"
    ci, kind = t.get("median_ratio_ci"), t.get("median_ratio_ci_kind")
    # a null end is undetermined: a one-sided interval is written as the bound it is
    if kind == "two_sided":
        r += " [%.2f, %.2f]" % (ci[0], ci[1])
    elif kind == "lower_bound_only":
        r += " [≥ %.2f]" % ci[0]
    elif kind == "upper_bound_only":
        r += " [≤ %.2f]" % ci[1]
    elif kind == "undetermined":
        r += " [–]"
    return r

args = sys.argv[1:]
level = None
rows = []
for label, path in zip(args[::2], args[1::2]):
    c = json.load(open(path))["campaign"]
    level = c["ratio_ci"]["level"]
    # paired over the starts unless a run's controllers had different starts
    cells = [label if c["ratio_ci"].get("paired") is not False else label + " (unpaired bootstrap)"]
    for t in c["thresholds"]:
        tip, ad = t["controllers"]["tip"], t["controllers"]["adaptive"]
        cells.append("%s (%d/%d) / %s (%d/%d)" % (
            median(tip), tip["converged"], tip["converged"] + tip["censored"],
            median(ad), ad["converged"], ad["converged"] + ad["censored"]))
        cells.append(ratio(t))
    rows.append(cells)
ths = [t["threshold_mm"] for t in c["thresholds"]]
head = ["variant"]
for mm in ths:
    head += ["%g mm: tip / adaptive median, s (converged)" % mm, "%g mm: ratio [%g %% CI]" % (mm, level * 100)]
print("| " + " | ".join(head) + " |")
print("|" + "---|" * len(head))
for r in rows:
    print("| " + " | ".join(r) + " |")
EOF
