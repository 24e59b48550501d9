#!/usr/bin/python3
"""keyhole serve over a real WebSocket client (Debian's python3-websockets): the token,
the Origin check, hello/scene/state, a 10 mm tip target to convergence, malformed and
oversized messages, watchers and control, the stdin console beside the pages, SIGINT.

  test_protocol.py KEYHOLE SOURCE_DIR          the protocol
  test_protocol.py KEYHOLE SOURCE_DIR rate     the state rate over 5 s (Release only)
"""
import asyncio
import json
import os
import re
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request

import websockets

KEYHOLE, SRC = sys.argv[1], sys.argv[2]
MODE = sys.argv[3] if len(sys.argv) > 3 else "protocol"
SCENE = os.path.join(SRC, "scenes", "orifices", "foam.yaml")

failures = []


def check(name, ok, detail=""):
    print(("ok   " if ok else "FAIL ") + name + ("" if ok else "  " + str(detail)[:400]), flush=True)
    if not ok:
        failures.append(name)


def start(*extra):
    p = subprocess.Popen([KEYHOLE, "serve", SCENE, "--port", "0", *extra], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1)
    line = p.stdout.readline()
    m = re.match(r"keyhole serve: (http://127\.0\.0\.1:(\d+))/\?token=([0-9a-f]{32})$", line.strip())
    if not m:
        p.kill()
        raise SystemExit("no URL on the first line: %r %s" % (line, p.stderr.read()))
    return p, m.group(1), m.group(3)


def http_status(url, headers=None):
    try:
        with urllib.request.urlopen(urllib.request.Request(url, headers=headers or {}), timeout=10) as r:
            return r.status, r.headers, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.headers, b""


async def refused(uri, origin):
    try:
        async with websockets.connect(uri, origin=origin, open_timeout=10):
            return None
    except websockets.exceptions.InvalidStatusCode as e:
        return e.status_code


class Client:
    """One page: replies matched by id, the latest state kept."""

    def __init__(self, ws):
        self.ws, self.state, self.others = ws, None, []
        self.replies = asyncio.Queue()

    async def pump(self):
        try:
            async for raw in self.ws:
                m = json.loads(raw)
                if m["type"] == "state":
                    self.state = m
                elif m["type"] == "reply":
                    await self.replies.put(m)
                else:
                    self.others.append(m)
        except websockets.exceptions.ConnectionClosed:
            pass

    async def reply(self, timeout=10):
        return await asyncio.wait_for(self.replies.get(), timeout)

    async def cmd(self, id_, line):
        await self.ws.send(json.dumps({"id": id_, "cmd": line}))
        r = await self.reply()
        assert r["id"] == id_, r
        return r


async def connect(base, token):
    ws = await websockets.connect(base.replace("http", "ws") + "/ws?token=" + token, origin=base,
                                  max_size=None, open_timeout=10)
    hello = json.loads(await asyncio.wait_for(ws.recv(), 10))
    scene = json.loads(await asyncio.wait_for(ws.recv(), 10))
    c = Client(ws)
    c.task = asyncio.ensure_future(c.pump())
    return c, hello, scene


async def protocol(p, base, token):
    ws_base = base.replace("http", "ws")
    # HTTP: the token on every request, no directory traversal
    st, _, _ = http_status(base + "/")
    check("GET / without the token: 403", st == 403, st)
    st, _, _ = http_status(base + "/three/three.module.js?token=" + "0" * 32)
    check("a wrong token: 403", st == 403, st)
    st, hdr, body = http_status(base + "/three/three.module.js?token=" + token)
    with open("/usr/share/javascript/three/three.module.js", "rb") as f:
        check("Debian's three.js with the token", st == 200 and body == f.read(), st)
    check("three.js is JavaScript", st == 200 and hdr["Content-Type"].startswith("text/javascript"), hdr)
    st, _, _ = http_status(base + "/three/three.module.js", {"Cookie": "keyhole_token=" + token})
    check("the token as a cookie", st == 200, st)
    for bad in ["/three/../../../../etc/passwd", "/three/%2e%2e/%2e%2e/etc/passwd", "/static/.hidden",
                "/three//etc/passwd", "/three/examples/../three.js"]:
        st, _, _ = http_status(base + bad + "?token=" + token)
        check("no traversal: %s -> 404" % bad, st == 404, st)

    # WebSocket: token and Origin
    check("WebSocket without the token: refused (403)", await refused(ws_base + "/ws", base) == 403)
    check("WebSocket with a wrong token: refused",
          await refused(ws_base + "/ws?token=" + "f" * 32, base) == 403)
    check("WebSocket from a foreign Origin: refused",
          await refused(ws_base + "/ws?token=" + token, "http://evil.example:8080") == 403)
    check("WebSocket from another port's Origin: refused",
          await refused(ws_base + "/ws?token=" + token, "http://127.0.0.1:1") == 403)

    a, hello, scene = await connect(base, token)
    check("hello", hello["type"] == "hello" and hello["control"] is True and hello["rate_hz"] == 30
          and hello["dt"] == 0.001 and "session" in hello["trials"]
          and hello["controllers"] == ["wrist", "tip", "adaptive"] and "rls" in hello["estimators"], hello)
    check("then the scene", scene["type"] == "scene", scene)
    aim = hello.get("aim") or {}
    region = aim.get("region") or {}
    check("the aim's rule in the hello: 20 mm of reach, the foam's channel from its entry, 40 mm across",
          aim.get("reach") == 0.02 and region.get("entry") == [0.25, 0.2, -0.3] and region.get("axis") == [0, 1, 0]
          and region.get("radius") == 0.04, hello)
    # the session starts paused at t = 0 and stays there until a page runs it
    await asyncio.sleep(0.5)
    s0 = a.state
    check("starts paused at t = 0", s0 is not None and s0["paused"] is True and s0["t"] == 0.0, s0)
    r = await a.cmd(90, "move 0.03 0 0")
    check("a target beyond the reach: refused", r["ok"] is False and "within 20.0 mm" in r["error"], r)
    r = await a.cmd(91, "undo")
    check("nothing to undo", r["ok"] is False and "nothing to undo" in r["error"], r)
    r = await a.cmd(92, "resume")
    check("resume", r["ok"] is True, r)
    await asyncio.sleep(0.5)
    s1 = a.state
    await asyncio.sleep(0.3)
    s2 = a.state
    check("states stream", s1 is not None and s2 is not None and s2["frame"] > s1["frame"] and s2["t"] > s1["t"],
          (s1, s2))
    keys = ["type", "frame", "t", "mode", "paused", "speed", "stopped", "converged", "W", "T", "T_d", "e", "F",
            "J_hat", "q"]
    check("a state's fields", s2 is not None and all(k in s2 for k in keys) and len(s2["J_hat"]) == 9
          and len(s2["q"]) == 6, s2)

    # every malformed message gets an error reply and changes nothing
    malformed = [
        ("not JSON", "mode adjust", None),
        ("truncated JSON", '{"id": 1, "cmd": "state"', None),
        ("not an object", "[1, 2]", None),
        ("a number", "42", None),
        ("an id that is a list", '{"id": [1], "cmd": "state"}', None),
        ("neither cmd nor echo", '{"id": 2}', 2),
        ("both cmd and echo", '{"id": 3, "cmd": "state", "echo": 1}', 3),
        ("cmd not a string", '{"id": 4, "cmd": 5}', 4),
        ("an unknown key", '{"id": 5, "cmd": "state", "x": 1}', 5),
        ("echo not a frame", '{"id": 6, "echo": "x"}', 6),
        ("echo negative", '{"id": 7, "echo": -3}', 7),
        ("an unknown command", '{"id": 8, "cmd": "fly away"}', 8),
        ("a bad mode", '{"id": 9, "cmd": "mode sideways"}', 9),
        ("a bad number", '{"id": 10, "cmd": "target 0.01 0 x"}', 10),
        ("too far", '{"id": 11, "cmd": "target 1 0 0"}', 11),
        ("a negative step", '{"id": 12, "cmd": "step -1"}', 12),
        ("a page may not write files", '{"id": 13, "cmd": "snapshot /tmp/keyhole-x.png"}', 13),
        ("a page may not quit", '{"id": 14, "cmd": "quit"}', 14),
        ("a line too long", json.dumps({"id": 15, "cmd": "state " + "x" * 5000}), 15),
        ("nested 20000 deep", "[" * 20000 + "]" * 20000, None),
        ("a lone surrogate (not UTF-8)", '{"id": 16, "cmd": "mode \\udcff"}', None),
    ]
    for name, text, id_ in malformed:
        await a.ws.send(text)
        try:
            r = await a.reply()
            check("malformed, %s: an error reply" % name, r["ok"] is False and r["id"] == id_ and r["error"], r)
        except asyncio.TimeoutError:
            check("malformed, %s: an error reply" % name, False, "no reply")
    await a.ws.send(b"\x00\x01binary")
    r = await a.reply()
    check("a binary message: an error reply", r["ok"] is False and "binary" in r["error"], r)
    check("the trial is untouched", a.state["mode"] == "locked" and a.state["stopped"] is None, a.state)
    # a flood: the page waits (backpressure), nothing is lost, the order holds
    for i in range(500):
        await a.ws.send(json.dumps({"id": 1000 + i, "cmd": "state"}))
    got = []
    try:
        for _ in range(500):
            got.append((await a.reply(30))["id"])
    except asyncio.TimeoutError:
        pass
    check("500 messages at once: 500 replies, in order", got == list(range(1000, 1500)), got[-3:])

    # a second page watches: it reads, it cannot command
    b, hello_b, _ = await connect(base, token)
    check("a second page watches", hello_b["control"] is False, hello_b)
    r = await b.cmd(1, "mode adjust")
    check("a watcher's command: an error reply", r["ok"] is False and "watching" in r["error"], r)
    r = await b.cmd(2, "state")
    check("a watcher may read the state", r["ok"] is True and r["state"]["mode"] == "locked", r)
    r = await b.cmd(3, "control")
    check("control is taken while the first page is there", r["ok"] is False and r["control"] is False, r)

    # a 10 MB message closes its own connection (1009), the server and the others go on
    c, _, _ = await connect(base, token)
    try:
        await c.ws.send("x" * (10 * 1024 * 1024))
        await asyncio.wait_for(c.task, 10)
    except websockets.exceptions.ConnectionClosed:
        pass
    check("a 10 MB message is refused (close 1009)", c.ws.close_code == 1009 and c.ws.close_reason == "message too big",
          (c.ws.close_code, c.ws.close_reason))
    f0 = a.state["frame"]
    await asyncio.sleep(0.3)
    check("the others still stream after it", a.state["frame"] > f0)
    d, hello_d, _ = await connect(base, token)
    check("the server still accepts pages", hello_d["type"] == "hello")
    await d.ws.close()

    # a snapshot: the renderer's PNG in the reply, or an error that says it is unavailable
    r = await a.cmd(17, "snapshot")
    check("snapshot: a PNG or 'rendering unavailable'",
          (r["ok"] is True and r["png"].startswith("iVBORw0KGgo")) or
          (r["ok"] is False and "rendering unavailable" in r["error"]), {k: str(v)[:80] for k, v in r.items()})

    # the stdin console drives the same session
    p.stdin.write("state\n")
    p.stdin.flush()
    line = json.loads(p.stdout.readline())
    check("the stdin console answers beside the pages", line["ok"] is True and line["command"] == "state", line)

    # adjust: a 10 mm tip target, run (fast) until the trial says converged
    r = await a.cmd(20, "mode adjust")
    check("mode adjust", r["ok"] is True and r["state"]["mode"] == "adjust", r)
    r = await a.cmd(21, "speed 10")
    check("speed 10", r["ok"] is True, r)
    r = await a.cmd(22, "target 0.01 0 0")
    check("a 10 mm target", r["ok"] is True and abs(r["state"]["e_mm"] - 10.0) < 0.5, r)
    # states already on their way when the target was set still show the old one (on a
    # slow machine, under the sanitizers, several are): only later ones count
    t_target = r["state"]["t"] if r.get("state") and r["state"].get("t") is not None else 0.0
    deadline = time.monotonic() + 60
    converged = None
    while time.monotonic() < deadline:
        await asyncio.sleep(0.05)
        s = a.state
        if s["stopped"] is not None:
            break
        if s["converged"] and s["t"] > max(1.0, t_target + 0.05):
            converged = s
            break
    check("converged, within 60 s of wall time", converged is not None and converged["e"] <= 5e-4, a.state)
    if converged:
        d = [x - y for x, y in zip(converged["T_d"], s1["T"])]
        check("T_d is 10 mm along x from the start tip", abs(d[0] - 0.01) < 1e-4 and abs(d[1]) < 1e-4
              and abs(d[2]) < 1e-4, d)

    # a state each `frame`, echoed: the latency is measured and reported
    for _ in range(20):
        await asyncio.sleep(0.03)
        await a.ws.send(json.dumps({"echo": a.state["frame"]}))
    r = await a.cmd(23, "stats")
    lat = r["stats"]["latency"]
    check("echoes measured (stats)", r["ok"] and lat["echoes"] >= 10 and lat["median_ms"] >= 0, r)
    check("the machine keeps up (compute < 1 s per simulated s)", r["stats"]["compute_per_sim_s"] < 1.0, r)

    # the controlling page closes: control is free, the watcher takes it
    await a.ws.close()
    for _ in range(100):
        if any(m["type"] == "control" and m.get("free") for m in b.others):
            break
        await asyncio.sleep(0.05)
    check("the watcher hears that control is free", any(m["type"] == "control" for m in b.others), b.others)
    r = await b.cmd(4, "control")
    check("the watcher takes control", r["ok"] is True and r["control"] is True, r)
    r = await b.cmd(5, "mode locked")
    check("and commands", r["ok"] is True and r["state"]["mode"] == "locked", r)
    r = await b.cmd(6, "reset")
    check("reset restarts", r["ok"] is True and r["state"]["t"] < 0.5, r)
    for _ in range(200):
        if any(m["type"] == "scene" for m in b.others):
            break
        await asyncio.sleep(0.05)
    check("the scene is sent again after reset", any(m["type"] == "scene" for m in b.others),
          [m["type"] for m in b.others])
    await b.ws.close()


async def rate(base, token):
    a, hello, _ = await connect(base, token)
    frames = []
    t0 = time.monotonic()

    async def count():
        async for raw in a.ws:
            m = json.loads(raw)
            if m["type"] == "state":
                frames.append((time.monotonic(), m["frame"]))

    a.task.cancel()
    task = asyncio.ensure_future(count())
    await asyncio.sleep(5.0)
    task.cancel()
    n = len(frames)
    expected = 5.0 * hello["rate_hz"]
    check("states at %s Hz over 5 s: %d (expected %d +-20%%)" % (hello["rate_hz"], n, expected),
          abs(n - expected) <= 0.2 * expected)
    check("frames increase", all(b[1] > a_[1] for a_, b in zip(frames, frames[1:])))
    await a.ws.close()


def main():
    p, base, token = start()
    try:
        asyncio.run(protocol(p, base, token) if MODE == "protocol" else rate(base, token))
        # the protocol test stops the server with SIGINT, the rate test with SIGTERM
        sig = signal.SIGINT if MODE == "protocol" else signal.SIGTERM
        check("still running before the signal", p.poll() is None, p.poll())
        p.send_signal(sig)
        try:
            rc = p.wait(15)
        except subprocess.TimeoutExpired:
            rc = None
        check("%s: exit 0" % sig.name, rc == 0, rc)
        rest = p.stdout.read()
        check("a closing line with the latency", "keyhole serve: stopped at" in rest and
              ("latency median" in rest or MODE == "rate"), rest)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    if MODE == "protocol":
        # bad options: exit 2, a message
        r = subprocess.run([KEYHOLE, "serve", SCENE, "--rate", "5"], capture_output=True, text=True, timeout=30)
        check("--rate 5: exit 2", r.returncode == 2 and "--rate" in r.stderr, r.stderr)
        r = subprocess.run([KEYHOLE, "serve", SCENE, "--host", "localhost:80"], capture_output=True, text=True,
                           timeout=30)
        check("--host not an IP: exit 2", r.returncode == 2 and "--host" in r.stderr, r.stderr)
        r = subprocess.run([KEYHOLE, "serve", SCENE, "--reach", "0.5"], capture_output=True, text=True, timeout=30)
        check("--reach 0.5: exit 2", r.returncode == 2 and "--reach" in r.stderr, r.stderr)
    sys.exit(1 if failures else 0)


main()
