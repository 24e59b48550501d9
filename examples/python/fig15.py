"""Run the paper's experiment campaign and plot Fig. 15 (convergence times) with matplotlib.

    PYTHONPATH=build/python python3 examples/python/fig15.py [--out fig15.png]
        [--set key=value ...]

Fig. 15 of the paper: the time of convergence of each of the 40 trials, 20 per
controller (tip law with a fixed J_hat, and with the online estimate). A trial that
never converged is drawn at the top, marked, so no trial drops out of the figure.
"""
import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import keyhole  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="fig15.png")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    scene = keyhole.load_scene(ROOT / "scenes/paper/experiment.yaml", args.set)
    res = keyhole.run(scene, threads=args.threads)
    groups = {}
    for t in res.trials:
        groups.setdefault(t.summary["controller"], []).append(t.summary["convergence_time_s"])
    cap = scene.duration
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for k, (ctrl, times) in enumerate(groups.items()):
        xs = list(range(1, len(times) + 1))
        conv = [(x, y) for x, y in zip(xs, times) if y is not None]
        miss = [x for x, y in zip(xs, times) if y is None]
        ax.plot([x for x, _ in conv], [y for _, y in conv], "o-", label="%s (%d/%d converged)"
                % (ctrl, len(conv), len(times)), color="C%d" % k)
        if miss:
            ax.plot(miss, [cap] * len(miss), "x", color="C%d" % k, markersize=9)
    ax.set_xlabel("trial")
    ax.set_ylabel("time of convergence (s)")
    ax.set_ylim(0, cap * 1.05)
    ax.set_title("Fig. 15: convergence times (x: not converged in %g s)" % cap)
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    camp = res.summary.get("campaign", {})
    print("wrote %s (%d trials)" % (args.out, len(res.trials)))
    for th in camp.get("thresholds", []):
        print(json_line(th))


def json_line(th):
    import json
    return json.dumps({k: th[k] for k in th if k != "controllers"})


if __name__ == "__main__":
    main()
