#!/usr/bin/env python3
"""The page of `keyhole serve` in a real browser (Debian's chromium, headless, driven by
chromium-driver through selenium), against the real server.

    test_browser.py KEYHOLE SOURCE_DIR [--scene SCENE] [--measure SECONDS]

Opens the page, which must find the session paused at t = 0 with a *Run* button; takes the renderer's snapshot through the
page's button, sizes the view to it and takes a screenshot, which must draw what the
snapshot draws: not blank, and at the pixels where the page's own geometry puts the
arm's links, the arm's colour, the snapshot's pixels there. Then it clicks adjust,
types a 10 mm displacement and presses Move, waits (bounded) for the page to show
"converged" with the target where it was sent, clicks in the view 5 mm above the tip
(the target is shown and must not apply until *Apply target*), applies it and waits
again; a click 30 mm away must show refused (beyond the reach) with *Apply* disabled,
and *Undo* must return to the typed target; then a screenshot that must show the arm.
Last, in free mode, it drags the probe up the screen, and the tip must follow.
With --measure it then streams for SECONDS and prints the server's state-to-screen
latency (the page's echoes) and the
page's frame rate. The scene is scenes/examples/minimal.yaml unless --scene names
another (then the free-mode drag is left out). Exit 0 passed, 1 failed, 77 skipped (no browser installed).
"""
import base64
import io
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
DRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"

try:
    from PIL import Image
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
except ImportError as e:  # pragma: no cover - only where the packages are missing
    print("test_browser: skipped: %s (install python3-selenium, python3-pil)" % e)
    sys.exit(77)


class Failure(Exception):
    pass


def check(cond, what):
    if not cond:
        raise Failure(what)


def wait_for(what, pred, timeout):
    """pred() until it is truthy, at most `timeout` s; its value"""
    end = time.monotonic() + timeout
    while True:
        v = pred()
        if v:
            return v
        if time.monotonic() > end:
            raise Failure("timed out after %g s waiting for %s" % (timeout, what))
        time.sleep(0.1)


def start_server(keyhole, scene, log):
    p = subprocess.Popen([keyhole, "serve", scene, "--port", "0"], stdin=subprocess.DEVNULL,
                         stdout=subprocess.PIPE, stderr=log, text=True)
    end = time.monotonic() + 30
    for line in p.stdout:
        m = re.search(r"(http://127\.0\.0\.1:\d+/\?token=[0-9a-f]+)", line)
        if m:
            return p, m.group(1)
        if time.monotonic() > end:
            break
    p.kill()
    raise Failure("keyhole serve printed no URL")


def browser(profile):
    o = webdriver.ChromeOptions()
    o.binary_location = CHROMIUM
    # no GPU here: WebGL through ANGLE's software rasteriser (SwiftShader)
    for a in ["--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--use-gl=angle",
              "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--window-size=1400,900",
              "--force-device-scale-factor=1", "--user-data-dir=" + profile]:
        o.add_argument(a)
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(DRIVER), options=o)


def srgb_to_linear(c):
    c = c / 255.0
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def js(d, code, *args):
    return d.execute_script(code, *args)


def state(d):
    return js(d, "return window.keyhole && window.keyhole.state();")


def dist(a, b):
    return sum((x - y) ** 2 for x, y in zip(a, b)) ** 0.5


def wait_converged_at(d, target, tol, timeout, what):
    """the page shows converged with the trial's target at `target` (m, within tol)"""
    def ok():
        s = state(d)
        el = d.find_element(By.ID, "status")
        return (s and s["T_d"] and dist(s["T_d"], target) < tol and el.get_attribute("data-converged") == "true"
                and el.text == "converged" and s)
    return wait_for(what, ok, timeout)


def background(d):
    """the background as the page writes it (sRGB 8 bit)"""
    return [round(255 * (12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055))
            for c in js(d, "return keyhole.scene().background;")]


def screenshot(d, tmp, name):
    shot = Image.open(io.BytesIO(d.find_element(By.ID, "view").screenshot_as_png)).convert("RGB")
    shot.save(os.path.join(tmp, name))
    return shot


def check_drawn(d, shot, what):
    """not blank: WebGL really drew (a blank canvas is the background alone)"""
    W, H = shot.size
    sp, bg = shot.load(), background(d)
    drawn = sum(1 for j in range(0, H, 4) for i in range(0, W, 4)
                if max(abs(a - b) for a, b in zip(sp[i, j], bg)) > 30)
    total = len(range(0, H, 4)) * len(range(0, W, 4))
    colours = len(set(shot.getdata()))
    print("test_browser: %s: %.0f %% of the view drawn over the background, %d colours"
          % (what, 100.0 * drawn / total, colours))
    check(drawn > 0.05 * total and colours > 200, "%s: the view is blank (WebGL drew nothing)" % what)


def check_arm(d, shot, what, snap=None):
    """at the pixels where the page's geometry puts the arm's links (instances 0-2, in
    their interior), the arm's colour under the snapshot's shading, off the
    background, and (given the snapshot of the same instant and camera) its pixels"""
    W, H = shot.size
    sp, bg = shot.load(), background(d)
    pp = snap.load() if snap else None
    arm = js(d, "return keyhole.scene().instances.slice(0, 3).map(i => i.colour);")
    pts = js(d, """
        const out = [];
        for (let y = 6; y < arguments[1] - 6; y += 6)
          for (let x = 6; x < arguments[0] - 6; x += 6) {
            const k = keyhole.front(x, y);
            if (k >= 0 && k < 3 && [[4, 0], [-4, 0], [0, 4], [0, -4]].every(([a, b]) => keyhole.front(x + a, y + b) === k))
              out.push([x, y, k]);
          }
        return out;""", W, H)
    check(len(pts) >= 20, "%s: the arm is not in view (%d points)" % (what, len(pts)))
    like_arm = like_snapshot = lit = 0
    for x, y, k in pts:
        p = sp[x, y]
        lin = [srgb_to_linear(c) for c in p]
        ratio = [lin[c] / arm[k][c] for c in range(3)]
        # the arm's linear colour scaled by the shading (a highlight adds a little white)
        if max(ratio) - min(ratio) < 0.12 * max(ratio) + 0.02:
            like_arm += 1
        if pp and max(abs(a - b) for a, b in zip(p, pp[x, y])) <= 8:
            like_snapshot += 1
        if max(abs(a - b) for a, b in zip(p, bg)) > 25:
            lit += 1
    n = len(pts)
    print("test_browser: %s: %d arm points: %d of the arm's colour, %d off the background%s"
          % (what, n, like_arm, lit, ", %d as in the snapshot" % like_snapshot if pp else ""))
    check(like_arm >= 0.9 * n, "%s: the arm's points are not of its colour" % what)
    check(lit >= 0.6 * n, "%s: the arm's points are the background's" % what)
    if pp:
        check(like_snapshot >= 0.95 * n, "%s: the arm's points differ from the snapshot" % what)
        # the whole picture: the page draws what the snapshot draws
        differ = sum(1 for j in range(0, H, 2) for i in range(0, W, 2)
                     if max(abs(a - b) for a, b in zip(sp[i, j], pp[i, j])) > 24)
        total = len(range(0, H, 2)) * len(range(0, W, 2))
        print("test_browser: %s: %.2f %% of the pixels differ from the snapshot's" % (what, 100.0 * differ / total))
        check(differ < 0.01 * total, "%s: the page's picture differs from the snapshot's" % what)


def set_view_size(d, w, h):
    """the view's canvas at w x h CSS px (None: as the layout sizes it), redrawn"""
    js(d, "const c = document.getElementById('view'); c.style.width = arguments[0];"
          "c.style.height = arguments[1];", "%dpx" % w if w else "", "%dpx" % h if h else "")
    n0 = js(d, "return keyhole.framesDrawn();")
    wait_for("the view redrawn", lambda: js(d, "return keyhole.framesDrawn();") >= n0 + 2, 20)


def pause(d, paused):
    if (state(d) or {}).get("paused") is not paused:
        d.find_element(By.ID, "pause").click()
    wait_for("paused" if paused else "running", lambda: (state(d) or {}).get("paused") is paused, 10)


def finish(d, tmp):
    errors = [e for e in d.get_log("browser") if e["level"] == "SEVERE"]
    check(not errors, "the page logged errors: %s" % errors)
    print("test_browser: passed (pictures in %s)" % tmp)


def run(keyhole, src, scene, measure):
    default_scene = not scene
    scene = scene or os.path.join(src, "scenes/examples/minimal.yaml")
    tmp = tempfile.mkdtemp(prefix="keyhole_browser_")
    log = open(os.path.join(tmp, "serve.log"), "w")
    server, url = start_server(keyhole, scene, log)
    d = None
    try:
        d = browser(os.path.join(tmp, "profile"))
        d.get(url)
        wait_for("the page's first state and scene",
                 lambda: js(d, "return !!(window.keyhole && keyhole.state() && keyhole.scene());"), 30)
        check(js(d, "return keyhole.webgl();"), "the page has no WebGL")
        wait_for("control of the trial", lambda: d.find_element(By.ID, "mode-adjust").is_enabled(), 10)
        # the session starts paused at t = 0, and the page offers to run it
        s = state(d)
        check(s["paused"] is True and s["t"] == 0, "the session did not start paused at t = 0: %s" % s)
        check(d.find_element(By.ID, "pause").text == "Run", "the pause button reads %r at t = 0"
              % d.find_element(By.ID, "pause").text)

        # the page against the renderer: paused at the start pose (where the snapshot's
        # fitted camera is the page's), the snapshot through the page's button, the
        # view sized to it, a screenshot
        pause(d, True)
        d.find_element(By.ID, "snapshot").click()
        png = wait_for("the snapshot", lambda: js(d, "return keyhole.lastSnapshot();"), 60)
        snap = Image.open(io.BytesIO(base64.b64decode(png))).convert("RGB")
        snap.save(os.path.join(tmp, "snapshot.png"))
        set_view_size(d, *snap.size)
        shot = screenshot(d, tmp, "page_start.png")
        check(shot.size == snap.size, "the screenshot is %s, the snapshot %s" % (shot.size, snap.size))
        check_drawn(d, shot, "start")
        check_arm(d, shot, "start", snap)
        set_view_size(d, None, None)
        pause(d, False)

        # adjust, then a 10 mm displacement typed into the page
        d.find_element(By.ID, "mode-adjust").click()
        wait_for("adjust mode", lambda: (state(d) or {}).get("mode") == "adjust", 10)
        T0 = state(d)["T"]
        for field, v in (("dx", "10"), ("dy", "0"), ("dz", "0")):
            e = d.find_element(By.ID, field)
            e.clear()
            e.send_keys(v)
        d.find_element(By.ID, "target-go").click()
        target = [T0[0] + 0.010, T0[1], T0[2]]
        s = wait_converged_at(d, target, 2e-4, 60, "converged at the typed 10 mm target")
        check(dist(s["T"], target) < 1e-3, "converged but the tip is %g m from the target" % dist(s["T"], target))
        print("test_browser: converged at t = %.2f s after a typed 10 mm move" % s["t"])

        # a click in the view: the target 5 mm above the tip, on the plane facing the camera
        above = js(d, "return keyhole.aboveTip(0.005);")
        x, y = js(d, "return keyhole.project(arguments[0]);", above)
        canvas = d.find_element(By.ID, "view")
        w, h = canvas.size["width"], canvas.size["height"]
        ActionChains(d).move_to_element_with_offset(canvas, x - w / 2, y - h / 2).click().perform()
        # the click previews its target; nothing moves until it is applied
        aim = wait_for("the clicked target's preview", lambda: js(d, "return keyhole.aim();"), 10)
        check(aim["ok"], "a target 5 mm from the tip was refused: %s" % aim)
        time.sleep(0.3)
        check(dist(state(d)["T_d"], target) < 1e-6, "the clicked target applied before Apply")
        d.find_element(By.ID, "aim-apply").click()
        # one CSS pixel is under 1 mm at this distance
        s = wait_converged_at(d, above, 1.5e-3, 60, "converged at the target clicked in the view")
        print("test_browser: converged at t = %.2f s at the clicked target (%.2f mm from where clicked)"
              % (s["t"], 1e3 * dist(s["T_d"], above)))
        clicked = s["T_d"]

        # a click beyond the reach (30 mm from the tip) is shown refused and cannot apply
        far = js(d, "return keyhole.aboveTip(0.030);")
        x, y = js(d, "return keyhole.project(arguments[0]);", far)
        ActionChains(d).move_to_element_with_offset(canvas, x - w / 2, y - h / 2).click().perform()
        aim = wait_for("the far target's preview", lambda: js(d, "return keyhole.aim();"), 10)
        check(not aim["ok"] and "reach" in aim["text"], "a target 30 mm from the tip was not refused: %s" % aim)
        check(not d.find_element(By.ID, "aim-apply").is_enabled(), "Apply is enabled for a refused target")
        d.find_element(By.ID, "aim-cancel").click()
        wait_for("the preview gone", lambda: js(d, "return keyhole.aim();") is None, 10)
        check(dist(state(d)["T_d"], clicked) < 1e-6, "a refused click moved the target")

        # undo: back to the typed target
        d.find_element(By.ID, "undo").click()
        wait_for("the typed target again after undo", lambda: dist(state(d)["T_d"], target) < 1e-6, 10)
        s = wait_converged_at(d, target, 2e-4, 60, "converged at the typed target after undo")
        print("test_browser: undo returned to the typed target; converged at t = %.2f s" % s["t"])

        # converged: the screenshot shows the arm
        shot = screenshot(d, tmp, "page_converged.png")
        check_drawn(d, shot, "converged")
        check_arm(d, shot, "converged")

        if measure > 0:
            measure_latency(d, measure)

        if not default_scene:
            return finish(d, tmp)  # --scene measures; the drag is checked on the default scene

        # free mode: the probe dragged up the screen follows the pointer (the hand
        # pulls the shaft's end; the kinematic plant's T moves apart from it)
        d.find_element(By.ID, "mode-free").click()
        wait_for("free mode", lambda: (state(d) or {}).get("mode") == "free", 10)
        s = state(d)
        check(s["T_d"] is None and s["e"] is None, "free mode has a target")
        end0 = js(d, "return keyhole.shaftEnd();")
        # a point of the shaft the view shows (not behind a jaw)
        xy = None
        for f in (0.7, 0.8, 0.6, 0.9, 0.5, 0.4, 0.3):
            p = js(d, "return keyhole.project(arguments[0]);", [(1 - f) * a + f * b for a, b in zip(s["W"], end0)])
            if js(d, "return keyhole.front(arguments[0], arguments[1]);", *p) == 6:
                xy = p
                break
        check(xy, "the probe's shaft is not in view")
        x, y = xy
        ActionChains(d).move_to_element_with_offset(canvas, x - w / 2, y - h / 2).click_and_hold() \
            .move_by_offset(0, -15).pause(0.2).move_by_offset(0, -15).perform()
        want = js(d, "return keyhole.handTarget();")
        check(want, "the page holds no probe")
        wy = js(d, "return keyhole.project(arguments[0]);", want)[1]
        ey = js(d, "return keyhole.project(arguments[0]);", end0)[1]
        check(ey - wy > 15, "the hand does not pull up the screen: to y = %.0f px from %.0f" % (wy, ey))
        # the end settles where the pointer carried it, 2 mm, for 1 s
        settled = []
        def follows():
            ok = dist(js(d, "return keyhole.shaftEnd();"), want) < 2e-3
            settled.append(ok)
            return ok and len(settled) >= 10 and all(settled[-10:])
        wait_for("the probe's end following the pointer", follows, 20)
        ActionChains(d).release().perform()
        end = js(d, "return keyhole.shaftEnd();")
        print("test_browser: free mode: the dragged probe's end moved %.1f mm, %.2f mm from the pointer's place"
              % (1e3 * dist(end, end0), 1e3 * dist(end, want)))

        finish(d, tmp)
    except Failure:
        if d:
            try:
                d.save_screenshot(os.path.join(tmp, "failure.png"))
                print("test_browser: page log:", d.get_log("browser"))
            except Exception:
                pass
        log.flush()
        print("test_browser: server log (%s):\n%s" % (log.name, open(log.name).read()[-4000:]))
        raise
    finally:
        if d:
            d.quit()
        server.terminate()
        try:
            server.wait(10)
        except subprocess.TimeoutExpired:
            server.kill()


def measure_latency(d, seconds):
    f0, t0 = js(d, "return keyhole.framesDrawn();"), time.monotonic()
    time.sleep(seconds)
    fps = (js(d, "return keyhole.framesDrawn();") - f0) / (time.monotonic() - t0)
    size = js(d, "const c = document.getElementById('view'); return [c.width, c.height];")
    reply = d.execute_async_script("const done = arguments[arguments.length - 1];"
                                   "keyhole.command('stats').then(done);")
    print("test_browser: page %dx%d at %.1f frames/s; stats: %s" % (size[0], size[1], fps,
                                                                     json.dumps(reply.get("stats"))))


def main():
    args = sys.argv[1:]
    opts = {"--measure": "0", "--scene": ""}
    for k in opts:
        if k in args:
            i = args.index(k)
            opts[k] = args[i + 1]
            del args[i:i + 2]
    if len(args) != 2:
        print(__doc__)
        return 2
    if not (os.access(CHROMIUM, os.X_OK) and os.access(DRIVER, os.X_OK)):
        print("test_browser: skipped: no chromium / chromedriver (install chromium, chromium-driver)")
        return 77
    try:
        run(args[0], args[1], opts["--scene"], float(opts["--measure"]))
    except Failure as e:
        print("test_browser: FAILED: %s" % e)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
