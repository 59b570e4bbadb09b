"""report.html in a real browser (headless Chromium): the page is not blank, fits 800 px, every image
decodes, every in-page link resolves, a thumbnail opens full size, and nothing is logged as an error.

Skips when no Chromium is installed (CI installs Debian's `chromium`; TOPOEVAL_CHROMIUM names another).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess

import pytest

from _report_fixture import make_results


def _chromium() -> str | None:
    named = os.environ.get("TOPOEVAL_CHROMIUM")
    if named:
        return named
    return next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)


CHROMIUM = _chromium()
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no headless Chromium installed")

# collects errors from the first moment, then reports what the page holds once it has loaded
PROBE_HEAD = """<script>window.__errors=[];
addEventListener('error',function(e){window.__errors.push(e.message||('failed to load '+(e.target&&e.target.tagName)))},true);
</script>"""
PROBE_BODY = """<script>
addEventListener('load',function(){
  var imgs=[].slice.call(document.images);
  var links=[].slice.call(document.querySelectorAll('a[href]'));
  var t=location.hash?document.getElementById(location.hash.slice(1)):null;
  var img=t?t.querySelector('img'):null;
  var out={images:imgs.length,undecoded:imgs.filter(function(i){return !(i.complete&&i.naturalWidth>0)}).map(function(i){return i.alt}),
    links:links.length,
    unresolved:links.filter(function(a){var h=a.getAttribute('href');return h[0]!=='#'||!document.getElementById(h.slice(1))}).length,
    text:document.body.innerText.length,page_width:document.documentElement.scrollWidth,view_width:innerWidth,
    target_position:t?getComputedStyle(t).position:null,target_img_width:img?img.getBoundingClientRect().width:null,
    thumb_width:document.querySelector('.grid .fig:not(:target) img').getBoundingClientRect().width,errors:window.__errors};
  var pre=document.createElement('pre');pre.id='probe';pre.textContent=JSON.stringify(out);document.body.appendChild(pre);
});
</script>"""


def _run(args: list[str], tmp_path) -> subprocess.CompletedProcess:
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--no-first-run",
           f"--user-data-dir={tmp_path / 'profile'}", "--window-size=800,1200", "--enable-logging=stderr", "--v=0",
           "--virtual-time-budget=10000", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180)


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    folder = tmp_path_factory.mktemp("browser")
    report = make_results(folder / "results")
    text = report.read_text(encoding="utf-8")
    probe = folder / "probe.html"
    probe.write_text(text.replace("<head>", "<head>" + PROBE_HEAD, 1).replace("</body>", PROBE_BODY + "</body>", 1),
                     encoding="utf-8")
    return folder, report, probe


def _probe(url: str, tmp_path) -> tuple[dict, str]:
    proc = _run(["--dump-dom", url], tmp_path)
    m = re.search(r'<pre id="probe">(.*?)</pre>', proc.stdout, re.S)
    assert m, f"the page did not finish loading: {proc.stderr[-2000:]}"
    import html

    return json.loads(html.unescape(m.group(1))), proc.stderr


def test_images_decode_links_resolve_no_errors(pages, tmp_path):
    _, _, probe = pages
    out, log = _probe(probe.as_uri(), tmp_path)
    assert out["images"] == 2 * 2 * 2 + 1
    assert out["undecoded"] == []
    assert out["links"] > 0 and out["unresolved"] == 0
    assert out["text"] > 2000
    assert out["page_width"] <= out["view_width"], "the page is wider than an 800 px window"
    assert out["errors"] == []
    console = [ln for ln in log.splitlines() if "CONSOLE" in ln and ("ERROR" in ln or "error" in ln.lower())]
    assert console == []


def test_thumbnail_opens_full_size(pages, tmp_path):
    _, _, probe = pages
    out, _ = _probe(probe.as_uri() + "#fig-ov-0", tmp_path)
    assert out["target_position"] == "fixed"
    assert out["target_img_width"] > out["thumb_width"]


def test_page_is_not_blank(pages, tmp_path):
    from PIL import Image

    _, report, _ = pages
    shot = tmp_path / "shot.png"
    proc = _run([f"--screenshot={shot}", report.as_uri()], tmp_path)
    assert shot.exists(), proc.stderr[-2000:]
    with Image.open(shot) as im:
        grey = im.convert("L")
        lo, hi = grey.getextrema()
        dark = sum(grey.histogram()[:128])
    assert hi - lo > 100 and dark > 500, "the screenshot is blank"


def test_the_probe_sees_a_broken_image(pages, tmp_path):
    folder, _, probe = pages
    broken = folder / "broken.html"
    text = probe.read_text(encoding="utf-8")
    broken.write_text(re.sub(r"data:image/webp;base64,[^']{40}", "data:image/webp;base64,AAAA", text, count=1),
                      encoding="utf-8")
    out, _ = _probe(broken.as_uri(), tmp_path)
    assert len(out["undecoded"]) == 1 and out["errors"]
