#!/usr/bin/env python3
"""`relais align` in a real browser: Debian's Chromium, headless, driven by Selenium.

For a Strecha view (laser-registered pose) and the first visp-cube frame:
  1. a recording folder in a temporary directory (no init.json: the page starts with the
     model in front of the camera); for Strecha the model is built by `relais model build`
     from the two middle views with their true poses, the aligned view being another one;
  2. `relais align DIR --port 0`, the page loaded;
  3. six correspondences clicked with the mouse: a model vertex where the page draws it,
     then its true place in the image (the true pose's projection, rounded to the page's
     pixels); the page solves the pose from four clicks on;
  4. "save"; init.json read back and compared with the truth: within 0.5° and 5 cm
     (Strecha), within 0.5° and 5 mm of ViSP's starting pose (cube);
  5. for the cube, `relais run` on its first 20 frames starts from that init.json.
Screenshots of the page go to docs/images/align-*.jpg.

Not in CI (the Chromium install and this run would take CI past its 30 minutes); run it:
    apt-get install -y chromium chromium-driver && pip install selenium numpy opencv-python-headless
    cargo build --release -p relais && python3 tests/browser/align_page.py
Exit code 0 when every check holds; 1 with the failed checks listed; 77 (skipped) when
the shared real data or the browser is absent.
"""

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "real"
RELAIS = ROOT / "target" / "release" / "relais"
IMAGES = ROOT / "docs" / "images"
CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"


def skip(why):
    print(f"SKIPPED: {why}")
    sys.exit(77)


def rotation_deg(a, b):
    c = (np.trace(np.asarray(a).T @ np.asarray(b)) - 1) / 2
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def project(K, R, t, X):
    """Pixels of world points X (n × 3) by X_c = R X + t, no distortion (both data sets
    are undistorted)."""
    Xc = (np.asarray(R) @ np.asarray(X).T).T + np.asarray(t)
    u = np.stack([K[0] * Xc[:, 0] / Xc[:, 2] + K[2], K[1] * Xc[:, 1] / Xc[:, 2] + K[3]], 1)
    return u, Xc[:, 2]


def strecha_folder(work):
    scene = SHARED / "strecha" / "fountain-P11"
    cams = json.loads((scene / "cameras.json").read_text())
    views = cams["views"]
    (work / "camera.json").write_text(json.dumps(
        {"K": cams["K"], "distortion": [0, 0, 0, 0], "size": cams["size"]}))
    n = len(views)
    a, b = (n - 1) // 2, (n - 1) // 2 + 1
    args = [str(RELAIS), "model", "build", "--camera", str(work / "camera.json")]
    for i in (a, b):
        pose = work / f"view{i}.json"
        pose.write_text(json.dumps({"R_CW": views[i]["R_CW"], "C": views[i]["C"]}))
        args += ["--view", str(scene / views[i]["image"]), "--pose", str(pose)]
    subprocess.run(args + ["--out", str(work / "model.json")], check=True,
                   stderr=subprocess.DEVNULL)
    view = views[a - 2]
    (work / "frames.csv").write_text(f"file,t\n{scene / view['image']},0\n")
    R = np.array(view["R_CW"])
    t = -R @ np.array(view["C"])
    return cams["K"], R, t, f"fountain-P11 view {view['image']}"


def cube_folder(work):
    cube = SHARED / "visp-cube"
    for f in ("camera.json", "model.cao"):
        shutil.copy(cube / f, work / f)
    frames = sorted((cube / "frames").iterdir())[:20]
    (work / "frames.csv").write_text(
        "file,t\n" + "".join(f"{f},{k / 30}\n" for k, f in enumerate(frames)))
    init = json.loads((cube / "init.json").read_text())
    R = np.array(init["R_CW"])
    t = -R @ np.array(init["C"])
    K = json.loads((cube / "camera.json").read_text())["K"]
    return K, R, t, "visp-cube frame 0000"


def start_server(work):
    proc = subprocess.Popen([str(RELAIS), "align", str(work), "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    line = proc.stdout.readline()
    if not line.startswith("listening on http://127.0.0.1:"):
        proc.kill()
        raise RuntimeError(f"relais align printed {line!r}")
    return proc, line.split()[-1]


def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--window-size=1400,900",
                 "--force-device-scale-factor=1"):
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)


def screenshot(driver, name):
    """The page as docs/images/NAME.jpg (JPEG keeps the repository small)."""
    import cv2
    png = np.frombuffer(driver.get_screenshot_as_png(), np.uint8)
    image = cv2.imdecode(png, cv2.IMREAD_COLOR)[:600, :1400]
    cv2.imwrite(str(IMAGES / f"{name}.jpg"), image, [cv2.IMWRITE_JPEG_QUALITY, 85])


def click_at(driver, x, y):
    """A real mouse click at client coordinates (x, y), through the W3C actions."""
    from selenium.webdriver.common.actions.action_builder import ActionBuilder
    actions = ActionBuilder(driver)
    actions.pointer_action.move_to_location(int(round(x)), int(round(y)))
    actions.pointer_action.click()
    actions.perform()


def choose_next(vertices, K, R, t, size, shown, chosen):
    """The next vertex to click: in front of the true camera and inside the image, drawn by
    the page inside the frame and at least 3 px from any other (a click on it, rounded to the page's pixels,
    selects it), and farthest in the true image from those already chosen."""
    u, z = project(K, R, t, vertices)
    w, h = size
    inside = (z > 0) & (u[:, 0] > 10) & (u[:, 0] < w - 10) & (u[:, 1] > 10) & (u[:, 1] < h - 10)
    shown = np.array([[np.nan, np.nan] if s is None else s for s in shown], float)
    ok = []
    for i in np.flatnonzero(inside):
        if i in chosen or np.isnan(shown[i]).any():
            continue
        if not (2 <= shown[i][0] < w - 2 and 2 <= shown[i][1] < h - 2):
            continue
        d = np.linalg.norm(shown - shown[i], axis=1)
        d[i] = np.inf
        if np.nanmin(d) >= 3:
            ok.append(i)
    if not ok:
        raise RuntimeError("no vertex is both in the view and apart from the others on the page")
    if not chosen:
        return ok[int(np.argmin(np.linalg.norm(u[ok] - u[ok].mean(0), axis=1)))], u
    d = np.min([np.linalg.norm(u[ok] - u[c], axis=1) for c in chosen], axis=0)
    return ok[int(np.argmax(d))], u


def align(name, folder, bounds):
    """Runs one page session; returns (failures, the saved pose, the folder)."""
    from selenium.webdriver.support.ui import WebDriverWait
    work = Path(tempfile.mkdtemp(prefix=f"relais-align-{name}-"))
    K, R, t, what = folder(work)
    proc, url = start_server(work)
    failures = []
    driver = browser()
    try:
        driver.get(url)
        WebDriverWait(driver, 20).until(
            lambda d: d.execute_script("return document.body.dataset.ready === '1'"))
        model = driver.execute_script("return relaisAlign.state.model")
        size = (model["camera"]["width"], model["camera"]["height"])
        vertices = np.array(model["vertices"])
        chosen = []
        for k in range(6):
            shown = driver.execute_script(
                "return relaisAlign.state.model.vertices.map((_, i) => relaisAlign.project(i))")
            i, true_px = choose_next(vertices, K, R, t, size, shown, chosen)
            chosen.append(i)
            p = driver.execute_script(f"return relaisAlign.project({i})")
            click_at(driver, *driver.execute_script(f"return relaisAlign.clientOf({p[0]}, {p[1]})"))
            selected = driver.execute_script("return relaisAlign.state.selected")
            if selected != i:
                failures.append(f"{name}: click {k + 1} selected vertex {selected}, not {i}")
                break
            u, v = true_px[i]
            click_at(driver, *driver.execute_script(f"return relaisAlign.clientOf({u}, {v})"))
            if k >= 3:
                WebDriverWait(driver, 20).until(
                    lambda d, n=k - 2: d.execute_script("return relaisAlign.state.solved") >= n)
        driver.find_element("id", "save").click()
        WebDriverWait(driver, 20).until(
            lambda d: d.execute_script("return relaisAlign.state.saved") is not None)
        IMAGES.mkdir(parents=True, exist_ok=True)
        screenshot(driver, f"align-{name}")
        # "refine" from the clicked pose: reported beside the clicks, not saved.
        driver.find_element("id", "refine").click()
        WebDriverWait(driver, 60).until(lambda d: d.execute_script(
            "return /^refine/.test(document.getElementById('status').textContent)"))
        status = driver.execute_script("return document.getElementById('status').textContent")
        pose = driver.execute_script("return relaisAlign.state.pose")
        C = -np.array(pose["R"]).T @ np.array(pose["t"])
        print(f"{name}: {status}; {rotation_deg(pose['R'], R):.3f}° and "
              f"{np.linalg.norm(C + R.T @ t) * 1000:.1f} mm from the reference")
        screenshot(driver, f"align-{name}-refined")
    finally:
        driver.quit()
        proc.terminate()
        proc.wait()
    saved = json.loads((work / "init.json").read_text())
    deg = rotation_deg(saved["R"], R)
    C_saved = -np.array(saved["R"]).T @ np.array(saved["t"])
    C_true = -R.T @ t
    metres = float(np.linalg.norm(C_saved - C_true))
    print(f"{name} ({what}): six clicks → init.json {deg:.3f}° and {metres * 1000:.1f} mm "
          f"from the reference")
    if not (deg <= bounds[0] and metres <= bounds[1]):
        failures.append(f"{name}: init.json {deg:.3f}° / {metres:.4f} m off, bounds "
                        f"{bounds[0]}° / {bounds[1]} m")
    return failures, saved, work


def run_starts_from_init(work, saved):
    out = work / "out"
    subprocess.run([str(RELAIS), "run", str(work), "--out", str(out)], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rows = (out / "estimate.tum").read_text().split("\n")
    first = [float(x) for x in rows[0].split()]
    C_saved = -np.array(saved["R"]).T @ np.array(saved["t"])
    metres = float(np.linalg.norm(np.array(first[1:4]) - C_saved))
    frames = sum(1 for r in rows if r.strip())
    print(f"cube: relais run from the saved init.json: {frames} poses, the first "
          f"{metres * 1000:.1f} mm from init.json's camera centre")
    return [] if metres < 0.005 and frames == 20 else [
        f"cube: relais run's first pose is {metres:.4f} m from init.json, {frames} poses"]


def main():
    if not SHARED.is_dir():
        skip(f"{SHARED} is absent (the shared real data)")
    if not (os.path.exists(CHROMIUM) and os.path.exists(CHROMEDRIVER)):
        skip("Chromium or ChromeDriver is absent (apt-get install chromium chromium-driver)")
    if not RELAIS.exists():
        skip(f"{RELAIS} is absent (cargo build --release -p relais)")
    failures = []
    f, _, work = align("strecha", strecha_folder, (0.5, 0.05))
    failures += f
    shutil.rmtree(work, ignore_errors=True)
    f, saved, work = align("cube", cube_folder, (0.5, 0.005))
    failures += f
    if not f:
        failures += run_starts_from_init(work, saved)
    shutil.rmtree(work, ignore_errors=True)
    for message in failures:
        print("FAILED:", message)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
