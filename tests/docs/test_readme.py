#!/usr/bin/env python3
"""The documentation example test: every fenced block of README.md and of the pages
under docs/ that it lists (PAGES, in the order the README once held them: blocks may
use what an earlier block wrote) is run or checked, in one scratch folder, as the
marker on the line before it says (a block without one fails):

  <!-- test: run -->              each line is a shell command run in a scratch folder
                                  that sees the repository's scenes/, assets/ and docs/
                                  with `keyhole` on the PATH; each must exit 0
  <!-- test: python -->           the block is run by Debian's /usr/bin/python3 in the
                                  scratch folder, with the build's Python package
  <!-- test: skip REASON -->      not run, for the reason given
  <!-- test: usage -->            each `keyhole SUB ...` line: `keyhole SUB --help`
                                  works and lists every --flag shown
  <!-- test: file PATH -->        the block is written to PATH in the scratch folder
  <!-- test: output COMMAND -->   COMMAND prints exactly the block
  <!-- test: shows FILE -->       the block is FILE without its comment lines
  <!-- test: fragment [BASE] -->  the block's top-level keys set into BASE (default
                                  scenes/examples/minimal.yaml, copied to the scratch
                                  folder's root) with --set: it validates
  <!-- test: fragment-lines [BASE] --> the same, one line at a time
  <!-- test: summary DIR TRIAL KEY DECIMALS --> the block's numbers are KEY of TRIAL
                                  in DIR/summary.json (written by an earlier block), to
                                  DECIMALS places
  <!-- test: layout -->           each path at a line's start exists

It also checks that the README's "Dependencies" table lists the packages of
scripts/install-deps.sh, that the scenes the documentation says scripts/main.sh
runs are the scenes it runs (and that they validate), and that every relative link
of these files names a file that exists.

usage: test_readme.py KEYHOLE SOURCE_DIR
"""
import json
import os
import re
import shlex
import subprocess
import sys
import tempfile

keyhole, src = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
readme = os.path.join(src, "README.md")
PAGES = ["README.md"] + ["docs/" + p for p in (
    "command-line.md", "scene-format.md", "outputs.md", "paper.md", "pictures.md", "orifices.md",
    "experiment.md", "sweeps-and-clusters.md", "estimators-sensors-targets.md", "python.md", "console.md",
    "benchmarks.md", "reliability.md", "architecture.md", "anatomy.md")]
failures = []
current = "README.md"


def fail(line, msg):
    failures.append("%s:%d: %s" % (current, line, msg))


def blocks(path):
    """(marker, marker line, fence line, text) for every fenced block."""
    lines = open(os.path.join(src, path), encoding="utf-8").read().split("\n")
    i = 0
    while i < len(lines):
        m = re.match(r"^( *)```", lines[i])
        if m:
            # a fence indented in a list item: its lines carry the same indent
            pad = m.group(1)
            start = i
            j = i + 1
            while j < len(lines) and lines[j] != pad + "```":
                j += 1
            marker = lines[start - 1].strip() if start > 0 else ""
            body = [ln[len(pad):] if ln.startswith(pad) else ln for ln in lines[start + 1:j]]
            yield marker, start, start + 1, "\n".join(body) + "\n"
            i = j + 1
        else:
            i += 1


work = tempfile.mkdtemp(prefix="keyhole-readme-")
bindir = os.path.join(work, ".bin")
os.makedirs(bindir)
os.symlink(keyhole, os.path.join(bindir, "keyhole"))
os.makedirs(os.path.join(work, "scenes"))
for d in os.listdir(os.path.join(src, "scenes")):
    os.symlink(os.path.join(src, "scenes", d), os.path.join(work, "scenes", d))
for d in ("assets", "docs"):
    os.symlink(os.path.join(src, d), os.path.join(work, d))
# build/: the build that made KEYHOLE (its python/ holds the Python package)
build = os.path.dirname(os.path.dirname(keyhole))
os.symlink(build, os.path.join(work, "build"))
env = dict(os.environ, PATH=bindir + os.pathsep + os.environ.get("PATH", ""))


def sh(cmd):
    return subprocess.run(["bash", "-c", cmd], cwd=work, env=env, capture_output=True, text=True, timeout=300)


def top_level(text):
    """{key: value text} of a YAML block's top-level keys (the value dedented)."""
    out, key, body = {}, None, []
    for ln in text.split("\n"):
        m = re.match(r"^([A-Za-z_][A-Za-z0-9_]*):(.*)$", ln)
        if m:
            if key:
                out[key] = body
            key, body = m.group(1), [m.group(2)]
        elif key is not None:
            body.append(ln)
    if key:
        out[key] = body
    result = {}
    for k, b in out.items():
        first, rest = b[0].strip(), [x for x in b[1:] if x.strip()]
        if rest:
            indent = min(len(x) - len(x.lstrip()) for x in rest)
            result[k] = "\n".join(x[indent:] for x in rest)
        else:
            result[k] = re.sub(r"\s+#.*$", "", first)
    return result


def validate_fragment(line, text, base):
    sets = []
    for k, v in top_level(text).items():
        sets += ["--set", k + "=" + v]
    if not sets:
        fail(line, "a fragment with no top-level key")
        return
    # the base is copied to the scratch folder's root, so that paths in the fragment
    # (meshes) resolve as in a scene at the repository's root
    copy = os.path.join(work, "fragment_base.yaml")
    with open(copy, "w") as f:
        f.write(open(os.path.join(src, base)).read())
    r = subprocess.run([keyhole, "validate", copy] + sets, cwd=work, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        fail(line, "the fragment does not validate in %s:\n%s" % (base, r.stderr))


count = 0
for current, marker, mline, fline, text in ((p,) + b for p in PAGES for b in blocks(p)):
    count += 1
    m = re.match(r"^<!-- test: (\S+)\s*(.*?)\s*-->$", marker)
    if not m:
        fail(fline, "a fenced block without a `<!-- test: ... -->` marker on the line before it")
        continue
    kind, arg = m.group(1), m.group(2)
    if kind == "skip":
        if not arg:
            fail(mline, "a skipped block must say why")
    elif kind == "python":
        if not os.path.isdir(os.path.join(build, "python", "keyhole")):
            fail(fline, "the build has no Python package in %s/python" % build)
            continue
        r = subprocess.run(["/usr/bin/python3", "-"], input=text, cwd=work, capture_output=True, text=True, timeout=300,
                           env=dict(env, PYTHONPATH=os.path.join(build, "python"), PYTHONDONTWRITEBYTECODE="1"))
        if r.returncode != 0:
            fail(fline, "the Python block exited with %d:\n%s" % (r.returncode, r.stderr[-3000:]))
    elif kind == "run":
        for cmd in text.split("\n"):
            cmd = re.sub(r"\s+#.*$", "", cmd).strip()
            if not cmd:
                continue
            r = sh(cmd)
            if r.returncode != 0:
                fail(fline, "`%s` exited with %d:\n%s" % (cmd, r.returncode, r.stderr))
    elif kind == "usage":
        for ln in text.split("\n"):
            words = ln.split()
            if len(words) < 2 or words[0] != "keyhole":
                continue
            sub = [] if words[1].startswith("--") else [words[1]]
            if words[1] == "--version":
                r = subprocess.run([keyhole, "--version"], capture_output=True, text=True)
                if r.returncode != 0:
                    fail(fline, "keyhole --version exited with %d" % r.returncode)
                continue
            r = subprocess.run([keyhole] + sub + ["--help"], capture_output=True, text=True)
            if r.returncode != 0:
                fail(fline, "`keyhole %s --help` exited with %d" % (" ".join(sub), r.returncode))
                continue
            for flag in re.findall(r"--[a-z][a-z-]*", ln):
                if flag not in r.stdout:
                    fail(fline, "`keyhole %s` has no option %s" % (sub[0], flag))
    elif kind == "file":
        path = os.path.join(work, arg)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        if os.path.islink(os.path.dirname(path)):
            fail(mline, "%s would land in the repository" % arg)
            continue
        with open(path, "w") as f:
            f.write(text)
    elif kind == "output":
        r = sh(arg)
        got = r.stdout + r.stderr
        if got != text:
            fail(fline, "`%s` prints\n%s\ninstead of\n%s" % (arg, got, text))
    elif kind == "shows":
        want = [ln for ln in open(os.path.join(src, arg)).read().split("\n") if ln and not ln.startswith("#")]
        got = [ln for ln in text.split("\n") if ln]
        if got != want:
            fail(fline, "the block is not %s (without its comments)" % arg)
    elif kind in ("fragment", "fragment-lines"):
        base = arg or "scenes/examples/minimal.yaml"
        if kind == "fragment":
            validate_fragment(fline, text, base)
        else:
            for ln in text.split("\n"):
                if ln.strip():
                    validate_fragment(fline, ln + "\n", base)
    elif kind == "summary":
        # DIR TRIAL KEY DECIMALS: the block's numbers are the trial's KEY in the
        # summary of the run an earlier block wrote to DIR, rounded
        out, trial, key, decimals = arg.split()
        out = os.path.join(work, out)
        if not os.path.exists(os.path.join(out, "summary.json")):
            fail(fline, "no earlier block wrote %s/summary.json" % arg.split()[0])
            continue
        summary = json.load(open(os.path.join(out, "summary.json")))
        value = [t for t in summary["trials"] if t["name"] == trial][0][key]
        flat = []
        stack = [value]
        while stack:
            v = stack.pop(0)
            if isinstance(v, list):
                stack = v + stack
            else:
                flat.append(v)
        shown = lambda v: re.sub(r"^-(0\.0*)$", r"\1", "%.*f" % (int(decimals), v))  # no "-0.000"
        want = [shown(v) for v in flat]
        got = [shown(float(g)) for g in re.findall(r"-?\d+\.\d+", text)]
        if got != want:
            fail(fline, "%s of trial %s in %s is %s, the page shows %s" % (key, trial, out, want, got))
    elif kind == "layout":
        for ln in text.split("\n"):
            if not ln.strip():
                continue
            path = ln.split()[0]
            if not os.path.exists(os.path.join(src, path)):
                fail(fline, "the layout names %s, which does not exist" % path)
    else:
        fail(mline, "unknown marker kind '%s'" % kind)

# The dependency table and scripts/install-deps.sh name the same packages.
readme_text = open(readme, encoding="utf-8").read()
deps = readme_text[readme_text.index("## Dependencies"):]
deps = deps[: deps.find("\n## ", 1)] if "\n## " in deps[1:] else deps
listed = set()
for row in re.findall(r"^\| (`.*?) \|", deps, re.M):
    listed |= set(re.findall(r"`([^`]+)`", row))
script = open(os.path.join(src, "scripts/install-deps.sh")).read()
pkgs = set(re.search(r'PKGS="([^"]*)"', script).group(1).replace("\\", " ").split())
if listed != pkgs:
    failures.append("README.md, Dependencies: only in the README: %s; only in scripts/install-deps.sh: %s"
                    % (sorted(listed - pkgs), sorted(pkgs - listed)))

# The scenes the documentation says scripts/main.sh runs are the ones it runs, and validate.
all_text = "\n".join(open(os.path.join(src, p), encoding="utf-8").read() for p in PAGES)
para = re.search(r"^`\./scripts/main\.sh` runs (.*?)\n\n", all_text, re.M | re.S)
said = set(re.findall(r"`(scenes/[^`]+\.yaml)`", para.group(1))) if para else set()
main = open(os.path.join(src, "scripts/main.sh")).read()
runs = set(re.findall(r"scenes/[A-Za-z0-9_/.-]+\.yaml", main))
if said != runs:
    failures.append("the main job runs %s, the documentation says %s" % (sorted(runs), sorted(said)))
for scene in sorted(runs):
    r = subprocess.run([keyhole, "validate", os.path.join(src, scene)], capture_output=True, text=True)
    if r.returncode != 0:
        failures.append("%s (run by scripts/main.sh) does not validate:\n%s" % (scene, r.stderr))

# Every relative link names a file (a page moved or renamed leaves none dangling).
for p in PAGES:
    text = open(os.path.join(src, p), encoding="utf-8").read()
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"^(https?:|mailto:|#)", target):
            continue
        path = os.path.normpath(os.path.join(src, os.path.dirname(p), target.split("#")[0]))
        if not os.path.exists(path):
            failures.append("%s: the link (%s) names no file" % (p, target))

subprocess.run(["rm", "-rf", work])
for f in failures:
    print("FAIL " + f)
print("%d fenced blocks checked, %d failures" % (count, len(failures)))
sys.exit(1 if failures or count == 0 else 0)
