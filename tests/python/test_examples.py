# Each example of examples/python runs, on short durations, and does what it says.
import re
import subprocess
import sys

from conftest import SRC

EX = SRC / "examples" / "python"


def run(script, *args):
    p = subprocess.run([sys.executable, str(EX / script), *args], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    return p.stdout


def test_tip_law_example_matches_the_builtin_law():
    out = run("tip_law.py", "--duration", "10")
    assert "tip law in Python: converged" in out
    gap = float(re.search(r"built-in tip law: (\S+) m", out).group(1))
    assert gap <= 1e-9


def test_rls_example_drives_the_foam():
    out = run("rls_estimator.py", "--duration", "4")
    m = re.search(r"convergence (\S+) s, (\d+) updates", out)
    assert m and int(m.group(2)) > 0
    f = re.search(r"at the end: (\S+) \(start (\S+)\)", out)
    assert float(f.group(1)) < float(f.group(2))  # the fit moved towards the probed J


def test_fig15_example_plots_every_trial(tmp_path):
    png = tmp_path / "fig15.png"
    out = run("fig15.py", "--out", str(png), "--set", "time.duration=3", "--set", "campaign.trials_per_controller=2",
              "--set", "time.settle=0.5")
    assert "(4 trials)" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
