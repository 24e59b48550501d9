#!/usr/bin/python3
"""keyhole serve under hostile clients: what one client can make the server hold.

  test_limits.py KEYHOLE SOURCE_DIR slow         a client that sends but never reads is
                                                 dropped and the server's RSS stays
                                                 bounded (a timing test: Release only)
  test_limits.py KEYHOLE SOURCE_DIR descriptors  under `ulimit -n 128`, 300 idle TCP
                                                 connections: no spin, a request with
                                                 the token is still answered
  test_limits.py KEYHOLE SOURCE_DIR origin       --host 0.0.0.0: the Origin of the
                                                 address a connection reached is the
                                                 page's own; names and others are not

Raw sockets throughout, so the client does exactly what it is meant to (a WebSocket
library reads on its own). Every server started here is stopped here, by its pid.
"""
import base64
import os
import re
import select
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

KEYHOLE, SRC, MODE = sys.argv[1], sys.argv[2], sys.argv[3]
SCENE = os.path.join(SRC, "scenes", "orifices", "foam.yaml")
failures = []


def check(name, ok, detail=""):
    print(("ok   " if ok else "FAIL ") + name + ("" if ok else "  " + str(detail)[:400]), flush=True)
    if not ok:
        failures.append(name)


def start(argv, host="127.0.0.1"):
    p = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         bufsize=1)
    line = p.stdout.readline()
    m = re.match(r"keyhole serve: http://%s:(\d+)/\?token=([0-9a-f]{32})$" % re.escape(host), line.strip())
    if not m:
        p.kill()
        p.wait()
        raise SystemExit("no URL on the first line: %r %s" % (line, p.stderr.read()))
    return p, int(m.group(1)), m.group(2)


def stop(p):
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
        try:
            rc = p.wait(15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
            rc = None
        check("SIGTERM: exit 0", rc == 0, rc)


def rss_mb(pid):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return 0.0


def cpu_s(pid):
    with open("/proc/%d/stat" % pid) as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def handshake(addr, port, token, host=None, origin=None, small=False):
    """A WebSocket handshake by hand: (status, socket, the bytes read past the headers).
    small: small socket buffers, so that what is not read, or not sent, shows soon."""
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    if small:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)
    s.settimeout(10)
    s.connect((addr, port))
    host = host or "%s:%d" % (addr, port)
    origin = origin or "http://" + host
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(("GET /ws?token=%s HTTP/1.1\r\nHost: %s\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               "Sec-WebSocket-Key: %s\r\nSec-WebSocket-Version: 13\r\nOrigin: %s\r\n\r\n"
               % (token, host, key, origin)).encode())
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = s.recv(4096)
        if not chunk:
            break
        head += chunk
    m = re.match(rb"HTTP/1\.1 (\d+)", head)
    return (int(m.group(1)) if m else None), s, head.partition(b"\r\n\r\n")[2]


def frame(text):
    """A masked text frame (a client's)."""
    data = text.encode()
    mask = os.urandom(4)
    n = len(data)
    head = bytes([0x81]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack("!H", n))
    return head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data))


def read_frames(s, deadline, buf):
    """Reads server frames until a close frame, EOF, a reset or the deadline: (close code,
    reason, how); buf (a bytearray) keeps a partial frame for the next call."""
    while time.monotonic() < deadline:
        # select, not a timeout on the socket: that would end the other thread's sendall
        if not select.select([s], [], [], 0.05)[0]:
            continue
        try:
            chunk = s.recv(1 << 20)
        except (ConnectionResetError, BrokenPipeError):
            return None, None, "reset"
        if not chunk:
            return None, None, "eof"
        buf += chunk
        while len(buf) >= 2:
            op, n = buf[0] & 0x0F, buf[1] & 0x7F
            at = 2
            if n == 126:
                if len(buf) < 4:
                    break
                n, at = struct.unpack("!H", buf[2:4])[0], 4
            elif n == 127:
                if len(buf) < 10:
                    break
                n, at = struct.unpack("!Q", buf[2:10])[0], 10
            if len(buf) < at + n:
                break
            payload = bytes(buf[at:at + n])
            del buf[:at + n]
            if op == 0x8:
                code = struct.unpack("!H", payload[:2])[0] if len(payload) >= 2 else None
                return code, payload[2:].decode(errors="replace"), "close"
    return None, None, "timeout"


def greeted(port, token, addr="127.0.0.1"):
    """A page connects and gets its hello: the server still serves."""
    try:
        st, s, data = handshake(addr, port, token)
    except OSError:
        return False
    try:
        if st != 101:
            return False
        s.settimeout(10)
        while len(data) < 64:
            chunk = s.recv(4096)
            if not chunk:
                break
            data += chunk
        return b'"hello"' in data
    except OSError:
        return False
    finally:
        s.close()


# A client that sends commands as fast as it can and never reads. The server's RSS is
# sampled all along: it must stay within 64 MB of where it started (the outgoing queue's
# bound is 8 MiB), the client must be dropped within 20 s, the memory must come back and
# the server must go on serving others.
def slow():
    p, port, token = start([KEYHOLE, "serve", SCENE, "--port", "0"])
    try:
        check("a page is served first", greeted(port, token))
        time.sleep(0.5)
        base = rss_mb(p.pid)
        st, s, _ = handshake("127.0.0.1", port, token, small=True)
        check("the non-reading client's handshake", st == 101, st)
        batch = b"".join(frame('{"id": %d, "cmd": "help"}' % i) for i in range(200))
        stopped = threading.Event()
        sent = [0]

        def flood():
            try:
                while not stopped.is_set():
                    s.sendall(batch)
                    sent[0] += 200
            except OSError:
                pass

        s.settimeout(None)
        t = threading.Thread(target=flood, daemon=True)
        t.start()
        peak, dropped, t0 = base, False, time.monotonic()
        deadline = t0 + 20
        while time.monotonic() < deadline:
            time.sleep(0.1)
            peak = max(peak, rss_mb(p.pid))
            if peak - base > 64:
                break  # the old server's way: no need to wait for 1 GB
            if not t.is_alive():
                dropped = True
                break
        stopped.set()
        print("  %.1f s: sent %d messages; RSS %.0f MB at the start, peak %.0f MB"
              % (time.monotonic() - t0, sent[0], base, peak), flush=True)
        check("the non-reading client is dropped within 20 s", dropped)
        check("RSS stays within 64 MB of the start (%.0f -> peak %.0f MB)" % (base, peak), peak - base <= 64)
        try:
            s.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        s.close()
        t.join(5)
        time.sleep(1.0)
        after = rss_mb(p.pid)
        check("the memory comes back: RSS within 24 MB of the start after the drop (%.0f MB)" % after,
              after - base <= 24)
        check("the server still greets pages", greeted(port, token))

        # the close reason: a client that stops reading until the server stops reading
        # it (past the bound: closing), then reads what waits, gets the close frame
        # (1008) before the socket closes (2 s). It reads when its sends stall for 1 s
        # (small socket buffers: that shows soon), for 0.5 s; no close frame then (a
        # loaded machine's stall), it stops reading again.
        st, s, buf = handshake("127.0.0.1", port, token, small=True)
        buf = bytearray(buf)
        s.settimeout(None)
        stopped.clear()
        sent[0] = 0
        t = threading.Thread(target=flood, daemon=True)
        t.start()
        last, still_since, reason = -1, time.monotonic(), (None, None, "the server never stopped reading")
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and t.is_alive():
            time.sleep(0.05)
            if sent[0] != last:
                last, still_since = sent[0], time.monotonic()
            elif last > 0 and time.monotonic() - still_since > 1.0:
                reason = read_frames(s, time.monotonic() + 0.5, buf)
                if reason[2] != "timeout":
                    break
                still_since = time.monotonic()
        stopped.set()
        try:
            s.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        s.close()
        t.join(5)
        check("a client past the bound: close 1008 'client too slow'",
              reason[0] == 1008 and reason[1] == "client too slow", reason)
    finally:
        stop(p)


# Under `ulimit -n 128`: 300 connections that never send a byte. The accept loop must not
# spin, a request with the token must be answered at once, the idle ones closed.
def descriptors():
    p, port, token = start(["sh", "-c", 'ulimit -n 128 && exec "$0" serve "$1" --port 0', KEYHOLE, SCENE])
    idle = []
    try:
        for _ in range(300):
            c = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            c.settimeout(5)
            c.connect(("127.0.0.1", port))
            idle.append(c)
        time.sleep(0.5)
        c0, t0 = cpu_s(p.pid), time.monotonic()
        time.sleep(2.0)
        busy = (cpu_s(p.pid) - c0) / (time.monotonic() - t0)
        check("300 idle connections: no spin (CPU %.0f%% of a core, at most 30%%)" % (100 * busy), busy <= 0.3)
        t1 = time.monotonic()
        try:
            with urllib.request.urlopen("http://127.0.0.1:%d/three/three.module.js?token=%s" % (port, token),
                                        timeout=5) as r:
                status = r.status
        except (urllib.error.URLError, OSError) as e:
            status = repr(e)
        check("a request with the token is answered (%.2f s)" % (time.monotonic() - t1), status == 200, status)
        check("a page is greeted beside them", greeted(port, token))
        # never a valid request: closed within a few seconds (5 s), every one
        deadline = time.monotonic() + 10
        open_ = 0
        for c in idle:
            c.settimeout(max(0.01, deadline - time.monotonic()))
            try:
                if c.recv(1) == b"":
                    continue
            except (ConnectionResetError, BrokenPipeError):
                continue
            except socket.timeout:
                pass
            open_ += 1
        check("the idle connections are closed within 10 s (%d left open)" % open_, open_ == 0)
    finally:
        for c in idle:
            c.close()
        stop(p)


def local_ipv4():
    """A non-loopback address of this machine, or None (no network)."""
    u = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        u.connect(("10.255.255.255", 1))
        a = u.getsockname()[0]
        return None if a.startswith("127.") or a == "0.0.0.0" else a
    except OSError:
        return None
    finally:
        u.close()


# --host 0.0.0.0: a page opened at any of the server's addresses may connect; a name,
# another address than the one reached, another port or a foreign Origin may not.
def origin():
    p, port, token = start([KEYHOLE, "serve", SCENE, "--port", "0", "--host", "0.0.0.0"], host="0.0.0.0")
    try:
        def status(addr, host=None, origin_=None):
            st, s, _ = handshake(addr, port, token, host, origin_)
            s.close()
            return st

        hp = lambda a: "%s:%d" % (a, port)  # noqa: E731
        check("the URL printed: Origin http://0.0.0.0:PORT", status("127.0.0.1", origin_="http://" + hp("0.0.0.0"))
              == 101)
        check("reached at 127.0.0.1, Host and Origin 127.0.0.1", status("127.0.0.1") == 101)
        check("reached at 127.0.0.2, Host and Origin 127.0.0.2", status("127.0.0.2") == 101)
        ip = local_ipv4()
        if ip:
            check("reached at %s (another machine's view), Host and Origin it" % ip, status(ip) == 101)
        else:
            print("  (no non-loopback IPv4 address here: that case is left out)")
        check("Origin of another address than the Host: refused",
              status("127.0.0.1", origin_="http://" + hp("127.0.0.2")) == 403)
        check("Host and Origin of an address not reached: refused",
              status("127.0.0.1", host=hp("127.0.0.2")) == 403)
        check("a name (DNS rebinding): refused", status("127.0.0.1", host=hp("localhost")) == 403)
        check("a name of another site: refused", status("127.0.0.1", host="evil.example:%d" % port) == 403)
        check("another port: refused", status("127.0.0.1", host="127.0.0.1:1") == 403)
        check("https: refused", status("127.0.0.1", origin_="https://" + hp("127.0.0.1")) == 403)
        check("no Origin: refused", status("127.0.0.1", origin_=" ") == 403)
        st, s, _ = handshake("127.0.0.1", port, "0" * 32)
        s.close()
        check("the token still needed", st == 403, st)
        check("a page is greeted", greeted(port, token, "127.0.0.2"))
    finally:
        stop(p)


{"slow": slow, "descriptors": descriptors, "origin": origin}[MODE]()
sys.exit(1 if failures else 0)
