#!/usr/bin/python3
"""keyhole serve's speed with a page attached: the foam scene at 1x, streaming states at
30 Hz to a WebSocket client (Debian's python3-websockets) that moves the tip 10 mm and
echoes every state's frame on receipt. The server's closing figures say whether the
simulation kept real time (real-time factor, compute per simulated second) and the
state-to-receipt latency (median, p95) of those echoes.

  bench/serve_realtime.py KEYHOLE [SECONDS] [SCENE] [OUT.csv]
"""
import asyncio
import json
import os
import re
import signal
import subprocess
import sys
import tempfile

import websockets

keyhole = sys.argv[1]
seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 20.0
here = os.path.dirname(os.path.abspath(__file__))
scene = sys.argv[3] if len(sys.argv) > 3 else os.path.join(here, "..", "scenes", "orifices", "foam.yaml")
out_csv = sys.argv[4] if len(sys.argv) > 4 else None

log = tempfile.NamedTemporaryFile(suffix=".json", delete=False).name
p = subprocess.Popen([keyhole, "serve", scene, "--port", "0", "--latency-log", log],
                     stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, text=True)
m = re.match(r"keyhole serve: (http://[^/]+)/\?token=(\w+)", p.stdout.readline())
base, token = m.group(1), m.group(2)


async def client():
    states = 0
    async with websockets.connect(base.replace("http", "ws") + "/ws?token=" + token, origin=base,
                                  max_size=None) as ws:
        await ws.send(json.dumps({"id": 1, "cmd": "mode adjust"}))
        await ws.send(json.dumps({"id": 2, "cmd": "target 0.01 0 0"}))

        async def pump():
            nonlocal states
            async for raw in ws:
                msg = json.loads(raw)
                if msg["type"] == "state":
                    states += 1
                    await ws.send(json.dumps({"echo": msg["frame"]}))

        task = asyncio.ensure_future(pump())
        await asyncio.sleep(seconds)
        task.cancel()
    return states


states = asyncio.run(client())
p.send_signal(signal.SIGINT)
closing = p.stdout.read().strip()
rc = p.wait(30)
fig = json.load(open(log))
os.unlink(log)
st, lat = fig["stats"], fig["latency"]
row = {
    "scene": os.path.basename(scene), "seconds": seconds, "states": states,
    "state_rate_hz": states / seconds, "sim_t_s": st["t"], "real_time_factor": st["real_time_factor"],
    "compute_per_sim_s": st["compute_per_sim_s"], "echo_median_ms": lat["median_ms"], "echo_p95_ms": lat["p95_ms"],
}
for k, v in row.items():
    print("%-18s %s" % (k, ("%.4g" % v) if isinstance(v, float) else v))
print(closing)
if out_csv:
    with open(out_csv, "w") as f:
        f.write(",".join(row) + "\n" + ",".join(str(v) for v in row.values()) + "\n")
sys.exit(rc)
