"""The one-page HTML reports in a real browser: `sc diagnose --html` (slider-crank and axis),
`sc identify --html`, and the wheel's `report_html`, opened from file:// in headless Chromium
driven over the DevTools protocol (a websocket, the `websocket-client` package), at desktop
width (1280 px), at tablet width (1024 px) and at phone width (375 px).

Each page must load without console errors, exceptions or script dialogs, request nothing but
itself, show the verdict and every figure (one of its two layouts: the narrow one below
1030 px; non-zero boxes, inside the viewport, no horizontal overflow of the page), every text
of every figure must read at 9 CSS px or more (the font size as rendered, measured with
getScreenCTM, and the text's box from getBoundingClientRect), and its copy button must work.
A full-page screenshot of each page at each width is saved in target/html-artefacts/ (or
$SC_HTML_ARTEFACTS).

Without Chromium (`chromium` on PATH, or $SC_CHROMIUM) the browser tests are skipped with a
message; scripts/test-all.sh installs it with apt-get where it can (as root), so on CI they run.
"""

import base64
import json
import os
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import pytest

import slidercrank as sc

REPO = Path(__file__).resolve().parents[2]
ARTEFACTS = Path(os.environ.get("SC_HTML_ARTEFACTS", REPO / "target" / "html-artefacts"))
WIDTHS = {"desktop": (1280, 900), "tablet": (1024, 768), "phone": (375, 812)}
#: The smallest figure text a page may show, CSS px.
MIN_TEXT_PX = 9.0
HOSTILE = "<script>alert('x')</script><img src=x onerror=alert(1)>"


def find_sc():
    """$SC_BIN, else the newest of target/release/sc and target/debug/sc (as test_cli.py)."""
    if os.environ.get("SC_BIN"):
        return Path(os.environ["SC_BIN"])
    found = [REPO / "target" / d / "sc" for d in ("release", "debug")]
    found = [p for p in found if p.is_file() and os.access(p, os.X_OK)]
    return max(found, key=lambda p: p.stat().st_mtime) if found else None


def find_chromium():
    for name in (os.environ.get("SC_CHROMIUM"), "chromium", "chromium-browser", "google-chrome"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


# ---------------------------------------------------------------------------------------------
# The pages
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def pages(tmp_path_factory, wheel):
    """Render the pages once: {name: path}."""
    exe = find_sc()
    if exe is None:
        pytest.skip("no sc binary (cargo build -p sc-cli builds target/debug/sc)")
    out = tmp_path_factory.mktemp("html")
    emps = REPO / "data" / "emps"
    runs = {
        "diagnose": ["diagnose", str(REPO / "data" / "paper_story.csv")],
        "axis": [
            "diagnose",
            "--mechanism",
            "axis",
            str(emps / "emps_estimation.csv"),
            "--validate",
            str(emps / "emps_validation_pulses.csv"),
            "--reference",
            str(emps / "emps_reference.json"),
        ],
        "identify": ["identify", str(REPO / "data" / "paper_sec52.csv"), "--no-progress"],
    }
    found = {}
    for name, args in runs.items():
        html, js = out / f"{name}.html", out / f"{name}.json"
        proc = subprocess.run(
            [str(exe), *args, "--out", str(js), "--html", str(html)],
            capture_output=True,
            text=True,
            timeout=1800,
            cwd=out,
        )
        assert proc.returncode == 0, proc.stderr
        assert f"html report written to {html}" in proc.stderr, proc.stderr
        found[name] = html
    # The wheel's pages of its own results for the same inputs (with the curves of the run),
    # of the CLI's report read back (JSON alone), and of a hostile copy of it (every text
    # poisoned).
    for name, result in wheel.items():
        found[f"wheel_{name}"] = out / f"wheel_{name}.html"
        found[f"wheel_{name}"].write_text(sc.report_html(result), encoding="utf-8")
    report = json.loads((out / "diagnose.json").read_text())
    found["wheel_json"] = out / "wheel_json.html"
    found["wheel_json"].write_text(sc.report_html(report), encoding="utf-8")
    found["hostile"] = out / "hostile.html"
    found["hostile"].write_text(sc.report_html(poison(report)), encoding="utf-8")
    return found


@pytest.fixture(scope="module")
def wheel():
    """What the wheel returns for the inputs of the CLI runs of `pages` (the same path
    strings, so the same names on the page), computed once."""
    emps = REPO / "data" / "emps"
    return {
        "diagnose": sc.diagnose(str(REPO / "data" / "paper_story.csv")),
        "axis": sc.diagnose_axis(
            str(emps / "emps_estimation.csv"),
            validate=str(emps / "emps_validation_pulses.csv"),
            reference=emps / "emps_reference.json",
        ),
        "identify": sc.identify(str(REPO / "data" / "paper_sec52.csv")),
    }


def poison(v):
    if isinstance(v, str):
        return v + HOSTILE
    if isinstance(v, list):
        return [poison(x) for x in v]
    if isinstance(v, dict):
        return {k: poison(x) for k, x in v.items()}
    return v


def test_pages_are_self_contained(pages):
    for name, path in pages.items():
        text = path.read_text(encoding="utf-8")
        assert text.startswith("<!DOCTYPE html>"), name
        assert text.count("<script") == 1, name
        assert "<img" not in text and "<script>alert" not in text, name
        bare = text.replace('xmlns="http://www.w3.org/2000/svg"', "")
        assert "http://" not in bare and "https://" not in bare, name
    figures = {n: pages[n].read_text().count('<figure id="fig-') for n in pages}
    for name, path in pages.items():  # each figure in both layouts
        text = path.read_text()
        assert text.count("<svg") == 2 * figures[name], name
        assert text.count(' class="narrow" ') == figures[name], name
    # The pages of a run carry the four figures of --plots (identify: one), the CLI's and the
    # wheel's alike; the page of the JSON alone, the gain ladder.
    assert figures == {
        "diagnose": 4, "axis": 4, "identify": 1,
        "wheel_diagnose": 4, "wheel_axis": 4, "wheel_identify": 1,
        "wheel_json": 1, "hostile": 1,
    }


FIGURES = {
    "diagnose": ["gain", "compare", "residual_time", "residual_angle"],
    "axis": ["axis_ladder", "axis_force", "axis_velocity", "axis_residual_velocity"],
    "identify": ["identify_compare"],
}


@pytest.mark.parametrize("name", list(FIGURES))
def test_the_wheel_writes_the_cli_page(pages, wheel, name):
    """report_html of the wheel's result is the page of `sc ... --html` for the same inputs,
    byte for byte once the wall time (the one number that differs) is the CLI's."""
    cli_page = pages[name].read_text(encoding="utf-8")
    wheel_page = pages[f"wheel_{name}"].read_text(encoding="utf-8")
    for page in (cli_page, wheel_page):
        ids = [f'id="fig-{stem}"' for stem in FIGURES[name]]
        assert all(i in page for i in ids), name
        assert [page.index(i) for i in ids] == sorted(page.index(i) for i in ids)  # in order
        assert "carries no curves" not in page
    cli = json.loads(pages[name].with_suffix(".json").read_text())
    result = wheel[name]
    assert {k: v for k, v in result.items() if k != "elapsed_s"} == {
        k: v for k, v in cli.items() if k != "elapsed_s"
    }
    result["elapsed_s"] = cli["elapsed_s"]
    assert sc.report_html(result) == cli_page
    assert result._repr_html_() == cli_page


def test_repr_html_is_the_page(pages):
    report = json.loads(pages["diagnose"].with_suffix(".json").read_text())
    assert sc.Result(report)._repr_html_() == sc.report_html(report)
    assert sc.report_html(json.dumps(report)) == sc.report_html(report)
    alone = sc.report_html(report)
    assert 'id="fig-gain"' in alone and 'id="fig-compare"' not in alone
    assert "carries no curves" in alone and "slidercrank.report_html" in alone
    with pytest.raises(ValueError, match="not a diagnosis report"):
        sc.report_html({"a": 1})
    with pytest.raises(ValueError, match="not valid JSON"):
        sc.report_html("{")


# ---------------------------------------------------------------------------------------------
# The browser
# ---------------------------------------------------------------------------------------------


class Browser:
    """Headless Chromium with one page, driven over the DevTools protocol."""

    def __init__(self, exe, profile):
        websocket = pytest.importorskip("websocket", reason="pip install websocket-client")
        args = [
            exe,
            "--headless",
            "--remote-debugging-port=0",
            "--remote-allow-origins=*",
            f"--user-data-dir={profile}",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-gpu",
            "--disable-extensions",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "about:blank",
        ]
        if os.geteuid() == 0:
            args.insert(1, "--no-sandbox")  # Chromium refuses to run as root otherwise.
        self.proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        port_file = Path(profile) / "DevToolsActivePort"
        deadline = time.time() + 60
        while not (port_file.is_file() and port_file.read_text().count("\n") >= 1):
            if self.proc.poll() is not None:
                raise RuntimeError(f"chromium exited: {self.proc.stderr.read().decode()[-2000:]}")
            if time.time() > deadline:
                raise RuntimeError("chromium wrote no DevToolsActivePort in 60 s")
            time.sleep(0.1)
        port = int(port_file.read_text().splitlines()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=30) as r:
            targets = json.load(r)
        page = next(t for t in targets if t["type"] == "page")
        self.ws = websocket.create_connection(
            page["webSocketDebuggerUrl"], timeout=60, suppress_origin=True
        )
        self.next_id = 0
        self.events = []
        for domain in ("Page", "Runtime", "Network", "Log"):
            self.call(f"{domain}.enable")

    def call(self, method, **params):
        self.next_id += 1
        msg_id = self.next_id
        self.ws.send(json.dumps({"id": msg_id, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == msg_id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            if "method" in msg:
                self.events.append(msg)

    def wait_for(self, event, timeout=60):
        deadline = time.time() + timeout
        for e in self.events:
            if e["method"] == event:
                return e
        while time.time() < deadline:
            msg = json.loads(self.ws.recv())
            if "method" in msg:
                self.events.append(msg)
                if msg["method"] == event:
                    return msg
        raise TimeoutError(event)

    def evaluate(self, expression):
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True,
                      awaitPromise=True)
        if "exceptionDetails" in r:
            raise RuntimeError(r["exceptionDetails"])
        return r["result"].get("value")

    def close(self):
        try:
            self.ws.close()
        finally:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()


@pytest.fixture(scope="module")
def browser():
    exe = find_chromium()
    if exe is None:
        message = (
            "\n" + "!" * 78 + "\n"
            "!! SKIPPING THE BROWSER TESTS OF THE HTML REPORT: no Chromium found (install the\n"
            "!! `chromium` package, or set SC_CHROMIUM; scripts/test-all.sh installs it as root)\n"
            + "!" * 78
        )
        print(message)
        pytest.skip("no chromium: the HTML report was not checked in a browser")
    profile = tempfile.mkdtemp(prefix="sc-chromium-")
    b = Browser(exe, profile)
    yield b
    b.close()
    shutil.rmtree(profile, ignore_errors=True)


# What the page must show, measured in the page.
MEASURE = """(() => {
  const box = e => { const r = e.getBoundingClientRect();
    const s = getComputedStyle(e);
    return {left: r.left, right: r.right, width: r.width, height: r.height,
            shown: s.display !== 'none' && s.visibility !== 'hidden' && s.opacity !== '0'}; };
  const v = document.getElementById('verdict');
  const texts = [];
  for (const t of document.querySelectorAll('figure svg text')) {
    if (!t.textContent.trim() || !t.getClientRects().length) continue;  // empty, or hidden
    const r = t.getBoundingClientRect(), m = t.getScreenCTM();
    const rotated = Math.abs(m.b) > Math.abs(m.a);
    texts.push({
      text: t.textContent.trim().slice(0, 40),
      figure: t.closest('figure').id,
      // The font size as drawn: the SVG's font-size times the SVG's scale on the screen.
      px: parseFloat(getComputedStyle(t).fontSize) * Math.hypot(m.a, m.b),
      // The height of the text's line box (its width when the text runs upwards).
      line: rotated ? r.width : r.height,
    });
  }
  return {
    verdict: v ? Object.assign(box(v), {text: v.textContent}) : null,
    summary: (document.getElementById('summary') || {}).textContent || '',
    svgs: Array.from(document.querySelectorAll('svg')).map(box),
    figures: Array.from(document.querySelectorAll('figure[id^="fig-"]')).map(f => ({
      id: f.id,
      svgs: Array.from(f.querySelectorAll('svg')).map(
        s => Object.assign(box(s), {cls: s.getAttribute('class')})),
    })),
    texts: texts,
    scrollWidth: document.documentElement.scrollWidth,
    bodyScrollWidth: document.body.scrollWidth,
    innerWidth: window.innerWidth,
    scripts: document.scripts.length,
    images: document.images.length,
    title: document.title,
  };
})()"""

VERDICTS = {
    "diagnose": "Effects found",
    "wheel_diagnose": "Effects found",
    "wheel_json": "Effects found",
    "hostile": "Verdict unknown",
    "identify": "Identified by varpro",
}


@pytest.mark.parametrize("width", list(WIDTHS))
@pytest.mark.parametrize(
    "name", ["diagnose", "axis", "identify", "wheel_diagnose", "wheel_json", "hostile"]
)
def test_page_in_the_browser(browser, pages, name, width):
    w, h = WIDTHS[width]
    path = pages[name]
    url = path.resolve().as_uri()
    browser.call(
        "Emulation.setDeviceMetricsOverride",
        width=w,
        height=h,
        deviceScaleFactor=1,
        mobile=width == "phone",
    )
    browser.events.clear()
    browser.call("Page.navigate", url=url)
    browser.wait_for("Page.loadEventFired")
    time.sleep(0.3)  # late console messages
    m = browser.evaluate(MEASURE)

    # Nothing went wrong and nothing was fetched.
    errors = [
        e for e in browser.events
        if e["method"] == "Runtime.exceptionThrown"
        or e["method"] == "Page.javascriptDialogOpening"
        or (e["method"] == "Runtime.consoleAPICalled" and e["params"]["type"] in ("error", "assert"))
        or (e["method"] == "Log.entryAdded" and e["params"]["entry"]["level"] == "error")
    ]
    assert not errors, json.dumps(errors, indent=1)[:4000]
    requests = [
        e["params"]["request"]["url"] for e in browser.events
        if e["method"] == "Network.requestWillBeSent"
    ]
    others = [u for u in requests if u != url and not u.startswith("data:")]
    assert not others, others
    assert m["scripts"] == 1 and m["images"] == 0, m

    # The verdict and every figure are visible; nothing overflows the page's width.
    v = m["verdict"]
    assert v and v["shown"] and v["width"] > 0 and v["height"] > 0, v
    if name in VERDICTS:
        assert v["text"].startswith(VERDICTS[name]), v["text"]
    assert len(m["summary"]) > 40, m["summary"]
    assert m["figures"], "no figure"
    # Each figure shows one of its layouts: the narrow one below 1030 px, else the wide one.
    layout = "wide" if w > 1030 else "narrow"
    for f in m["figures"]:
        assert [s["cls"] for s in f["svgs"]] == ["wide", "narrow"], f
        shown = [s for s in f["svgs"] if s["shown"] and s["width"] > 0]
        assert [s["cls"] for s in shown] == [layout], (f["id"], f["svgs"])
        s = shown[0]
        assert s["width"] > 50 and s["height"] > 30, (f["id"], s)
        assert s["left"] >= -0.5 and s["right"] <= m["innerWidth"] + 0.5, (f["id"], s, m["innerWidth"])
    assert len(m["svgs"]) == 2 * len(m["figures"]), "an <svg> outside the figures"
    assert m["scrollWidth"] <= m["innerWidth"], m
    assert m["bodyScrollWidth"] <= m["innerWidth"], m

    # Every text of every figure reads: at least MIN_TEXT_PX as rendered, on any screen.
    assert len(m["texts"]) >= 10 * len(m["figures"]), len(m["texts"])
    assert {t["figure"] for t in m["texts"]} == {f["id"] for f in m["figures"]}
    small = [t for t in m["texts"] if t["px"] < MIN_TEXT_PX or t["line"] < MIN_TEXT_PX]
    assert not small, (width, sorted(small, key=lambda t: t["px"])[:5])

    # The copy button copies (the clipboard API, or the fallback) and says so.
    said = browser.evaluate(
        "(async () => { const b = document.querySelector('button.copy'); b.click();"
        " await new Promise(r => setTimeout(r, 300)); return b.textContent; })()"
    )
    assert said == "Copied", said

    # A full-page screenshot for a person to look at.
    metrics = browser.call("Page.getLayoutMetrics")
    size = metrics.get("cssContentSize") or metrics["contentSize"]
    shot = browser.call(
        "Page.captureScreenshot",
        format="png",
        captureBeyondViewport=True,
        clip={"x": 0, "y": 0, "width": w, "height": min(size["height"], 16000), "scale": 1},
    )
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    png = base64.b64decode(shot["data"])
    assert png.startswith(b"\x89PNG")
    (ARTEFACTS / f"{name}-{width}.png").write_bytes(png)
