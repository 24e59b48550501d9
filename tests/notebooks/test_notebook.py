"""examples/notebooks/quickstart.ipynb executed by Debian's Jupyter (jupyter nbconvert
--execute, the python3 kernel of python3-ipykernel), then its outputs read back: no
cell raised, the Trial cell shows the trial as a 480 x 360 PNG (its _repr_png_), the
plot cell a matplotlib figure, and the last cell's own check printed "ok" (the custom
controller converged on the built-in law's trajectory).

usage: test_notebook.py SOURCE_DIR   (PYTHONPATH: the build's python/ folder)
"""
import base64
import io
import os
import shutil
import subprocess
import sys
import tempfile

import nbformat
from PIL import Image


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def main(src):
    nbconvert = shutil.which("jupyter-nbconvert")
    if not nbconvert:
        fail("jupyter-nbconvert not found (scripts/install-deps.sh installs jupyter-nbconvert, python3-ipykernel)")
    book = os.path.join(src, "examples", "notebooks", "quickstart.ipynb")
    with tempfile.TemporaryDirectory() as out:
        # the kernel runs in the notebook's folder: PYTHONPATH made absolute
        path = os.pathsep.join(os.path.abspath(p) for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p)
        env = dict(os.environ, PYTHONPATH=path, KEYHOLE_SOURCE_DIR=src, PYDEVD_DISABLE_FILE_VALIDATION="1")
        r = subprocess.run([nbconvert, "--to", "notebook", "--execute", "--ExecutePreprocessor.timeout=300",
                            "--output-dir", out, book], cwd=os.path.dirname(book), env=env,
                           capture_output=True, text=True)
        if r.returncode != 0:
            fail("nbconvert --execute exited %d:\n%s" % (r.returncode, r.stderr[-3000:]))
        nb = nbformat.read(os.path.join(out, "quickstart.ipynb"), as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    errors = [o for c in code for o in c.outputs if o.output_type == "error"]
    if errors:
        fail("a cell raised: %s: %s" % (errors[0].ename, errors[0].evalue))
    if any(c.execution_count is None for c in code):
        fail("a code cell did not run")

    def pngs(cell):
        return [base64.b64decode(o.data["image/png"]) for o in cell.outputs
                if o.output_type in ("execute_result", "display_data") and "image/png" in o.get("data", {})]

    trial_cells = [c for c in code if "keyhole.Trial(scene" in c.source]
    shown = pngs(trial_cells[0]) if trial_cells else []
    if len(shown) != 1:
        fail("the Trial cell shows %d PNGs, expected its snapshot" % len(shown))
    img = Image.open(io.BytesIO(shown[0]))
    if img.size != (480, 360):
        fail("the trial's snapshot is %s, expected 480 x 360" % (img.size,))
    if len(set(img.convert("RGB").getdata())) < 50:
        fail("the trial's snapshot is nearly blank")
    plot_cells = [c for c in code if "plt.subplots" in c.source]
    if not plot_cells or len(pngs(plot_cells[0])) != 1:
        fail("the plot cell shows no figure")
    last = "".join(o.get("text", "") for o in code[-1].outputs if o.output_type == "stream")
    if not last.rstrip().endswith("ok"):
        fail("the last cell did not print ok: %r" % last)
    print("ok: quickstart.ipynb ran (%d code cells); the trial shown as a 480x360 PNG, the plot drawn, "
          "the custom law checked: %s" % (len(code), last.strip().splitlines()[0]))


if __name__ == "__main__":
    main(os.path.abspath(sys.argv[1]))
