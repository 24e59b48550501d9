#!/usr/bin/env python3
"""The include graph of src/ against the layer order of docs/architecture.md.

Every `#include "FOLDER/..."` in src/ is an arrow from the including file's folder to
FOLDER. An arrow may point down the layers (or stay in the folder); one that points
up, or sideways between two folders of one layer, is refused unless it is listed in
KNOWN below with the files that make it. KNOWN is today's debt: an entry whose
files no longer make the arrow must be removed (the test says so), so that the list
only shrinks.

usage: test_layers.py SOURCE_DIR
"""
import os
import re
import sys

src = os.path.join(os.path.abspath(sys.argv[1]), "src")

# the layers, bottom first (docs/architecture.md, "The layers")
LAYERS = [
    ["core"],
    ["render", "scene", "fem"],
    ["robot", "control", "orifice"],
    ["target", "sensor"],
    ["sim", "parse", "meshing"],
    ["plot"],
    ["io"],
    ["console"],
    ["serve"],
    ["cli"],
]
rank = {f: i for i, layer in enumerate(LAYERS) for f in layer}

# arrow -> the files that make it (relative to src/)
KNOWN = {
}

failures = []
made = {}
folders = sorted(d for d in os.listdir(src) if os.path.isdir(os.path.join(src, d)))
for d in folders:
    if d not in rank:
        failures.append("src/%s/ is in no layer: add it to docs/architecture.md and to LAYERS" % d)
for root, _, files in os.walk(src):
    for name in files:
        path = os.path.join(root, name)
        rel = os.path.relpath(path, src)
        here = rel.split(os.sep)[0]
        if here not in rank or not re.search(r"\.(c|h)pp$|\.def$", name):
            continue
        for target in re.findall(r'^\s*#\s*include\s+"([a-z_]+)/', open(path, encoding="utf-8").read(), re.M):
            if target == here or target not in rank:
                continue
            if rank[target] < rank[here]:
                continue
            made.setdefault((here, target), set()).add(rel)

for arrow, files in sorted(made.items()):
    allowed = KNOWN.get(arrow, set())
    for f in sorted(files - allowed):
        failures.append("%s includes %s/: an arrow %s -> %s that runs up (or across) the layers"
                        % (f, arrow[1], arrow[0], arrow[1]))
for arrow, files in sorted(KNOWN.items()):
    for f in sorted(files - made.get(arrow, set())):
        failures.append("KNOWN lists %s for %s -> %s, which no longer makes it: remove it" % (f, arrow[0], arrow[1]))

for f in failures:
    print("FAIL " + f)
print("%d arrows up the layers, all known: %s" % (sum(len(v) for v in made.values()),
      ", ".join("%s -> %s" % a for a in sorted(made))) if not failures else "%d failures" % len(failures))
sys.exit(1 if failures else 0)
