"""report.html of a quick reproduction opened in a real browser (headless Chromium): every image and GIF
loads, the verdict table has one row per claim, and the page as drawn is not blank.

Skips when ``/usr/bin/chromium`` is missing (Debian's ``chromium`` package; CI installs it). The
screenshot is written under pytest's temporary folder and its path printed (``-s`` shows it); with
``DQHYBRID_REPORT_SCREENSHOT=PATH`` it is copied to ``PATH`` as well.
"""

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
#: Running as root in a container needs --no-sandbox; without the background-networking flags
#: Chromium's own connections are refused many at a time (and slow it down).
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--hide-scrollbars",
    "--mute-audio",
]

#: Appended to a copy of the page beside it: after the load event, write what the page holds into the DOM.
PROBE = """<script>
window.addEventListener("load", () => {
  const imgs = Array.from(document.images).map(i => ({src: i.getAttribute("src"), complete: i.complete,
                                                       width: i.naturalWidth, height: i.naturalHeight}));
  const rows = Array.from(document.querySelectorAll("table.verdicts tr.verdict")).map(
      r => ({claim: r.dataset.claim, bg: getComputedStyle(r.querySelector("td.verdict")).backgroundColor}));
  const pre = document.createElement("pre");
  pre.id = "probe-result";
  pre.textContent = JSON.stringify({imgs, rows, height: document.documentElement.scrollHeight});
  document.body.appendChild(pre);
});
</script>
"""

pytestmark = pytest.mark.skipif(
    not CHROMIUM.exists(), reason="headless Chromium (/usr/bin/chromium, Debian's chromium package) is not installed"
)


def _chromium(args, user_data_dir, timeout=120):
    user_data_dir.mkdir(parents=True, exist_ok=True)
    return subprocess.run(
        [str(CHROMIUM), *FLAGS, f"--user-data-dir={user_data_dir}", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture(scope="module")
def browser_view(quick_report, tmp_path_factory):
    """What Chromium saw of the quick report: the probe's findings and a screenshot of the page."""
    out, doc = quick_report
    work = tmp_path_factory.mktemp("browser")
    probe = out / ".probe-report.html"  # beside report.html, so that its relative figure paths resolve
    html = (out / "report.html").read_text(encoding="utf-8")
    probe.write_text(html.replace("</body>", PROBE + "</body>"), encoding="utf-8")
    try:
        dom = _chromium(
            ["--virtual-time-budget=15000", "--window-size=1280,2000", "--dump-dom", probe.as_uri()],
            work / "profile-dom",
        )
    finally:
        probe.unlink()
    assert dom.returncode == 0, dom.stderr[-2000:]
    start = dom.stdout.find('<pre id="probe-result">')
    assert start >= 0, "the probe did not run (no load event?): " + dom.stdout[-500:]
    import html as h

    body = dom.stdout[start + len('<pre id="probe-result">') : dom.stdout.index("</pre>", start)]
    found = json.loads(h.unescape(body))
    shot = work / "report_screenshot.png"
    height = int(min(max(found["height"], 1000), 8000))  # the top of the page: verdict table, first figures
    s = _chromium(
        [
            "--virtual-time-budget=15000",
            f"--window-size=1280,{height}",
            f"--screenshot={shot}",
            (out / "report.html").as_uri(),
        ],
        work / "profile-shot",
    )
    assert s.returncode == 0 and shot.is_file(), s.stderr[-2000:]
    print(f"\nscreenshot of the report page as the test saw it: {shot}")
    if os.environ.get("DQHYBRID_REPORT_SCREENSHOT"):
        dest = Path(os.environ["DQHYBRID_REPORT_SCREENSHOT"])
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(shot, dest)
        print(f"copied to {dest}")
    return out, doc, found, shot


def test_every_image_and_gif_loaded(browser_view):
    out, _, found, _ = browser_view
    imgs = found["imgs"]
    assert imgs, "no image on the page"
    bad = [i for i in imgs if not (i["complete"] and i["width"] > 0 and i["height"] > 0)]
    assert not bad, bad
    gifs = [i for i in imgs if i["src"].endswith(".gif")]
    assert gifs and len(gifs) == len(list((out / "figures").glob("*.gif")))
    assert len(imgs) == len(list((out / "figures").glob("*.png"))) + len(gifs)


def test_the_verdict_table_has_one_row_per_claim_and_is_coloured(browser_view):
    _, doc, found, _ = browser_view
    claims = list(dict.fromkeys(c["id"] for c in doc["claims"]))
    assert sorted(r["claim"] for r in found["rows"]) == sorted(claims)
    colours = {v["id"]: r["bg"] for v, r in zip(doc["verdicts"], found["rows"])}
    hold = {colours[v["id"]] for v in doc["verdicts"] if v["verdict"] == "holds"}
    fail = {colours[v["id"]] for v in doc["verdicts"] if v["verdict"] == "does not hold"}
    assert len(hold) == 1 and len(fail) == 1 and hold != fail  # one colour per verdict kind
    assert "rgba(0, 0, 0, 0)" not in hold | fail  # painted, not transparent


def test_the_screenshot_is_not_blank(browser_view):
    from PIL import Image

    *_, shot = browser_view
    img = np.asarray(Image.open(shot).convert("RGB"))
    assert img.shape[0] >= 1000 and img.shape[1] == 1280
    img = img[::2, ::2]
    non_white = np.any(img < 245, axis=-1).mean()
    assert non_white > 0.03, f"only {non_white:.1%} of the screenshot is not white"
    colours = len(np.unique(img.reshape(-1, 3)[::5], axis=0))
    assert colours > 200, f"{colours} distinct colours: text and figures missing?"
    green = np.all(np.abs(img.astype(int) - (0xC8, 0xEC, 0xC9)) <= 3, axis=-1).sum()
    assert green > 250, "the verdict table's 'holds' colour is not on the screenshot"
