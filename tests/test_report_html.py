"""report.html as an HTML5 parser and a reader see it: valid, self-contained, every figure openable,
every metric defined with its unit and direction, the run's settings and caveats shown."""

from __future__ import annotations

import re

import pytest

from _report_fixture import make_results

html5lib = pytest.importorskip("html5lib")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    path = make_results(tmp_path_factory.mktemp("report"))
    return path.read_text(encoding="utf-8")


def test_parses_as_html5_without_errors(report):
    parser = html5lib.HTMLParser(strict=True)
    parser.parse(report)  # strict: the first parse error raises
    assert parser.errors == []


def _dom(report):
    return html5lib.parse(report, namespaceHTMLElements=False)


def test_self_contained(report):
    dom = _dom(report)
    for img in dom.iter("img"):
        assert img.get("src", "").startswith("data:image/webp;base64,")
        assert img.get("alt"), "every image has alt text"
    assert not dom.findall(".//script") and not dom.findall(".//link")
    assert "http:" not in report and "https:" not in report


def test_every_link_resolves_and_every_thumbnail_opens_full_size(report):
    dom = _dom(report)
    ids = {e.get("id") for e in dom.iter() if e.get("id")}
    links = [a.get("href") for a in dom.iter("a")]
    assert links and all(h.startswith("#") and h[1:] in ids for h in links)
    figures = [f for f in dom.iter("figure")]
    assert len(figures) == 2 * 2 * 2 + 1  # every overlay and the height curves
    for f in figures:
        opener = f.find("a")
        assert opener.get("href") == "#" + f.get("id") and opener.find("img") is not None
    assert ".fig:target" in report  # the full-size view is CSS only


def test_definitions_units_directions_settings(report):
    text = re.sub(r"<[^>]+>", " ", report)
    for label, unit, better in (("Components", "count", "lower"), ("Coverage", "fraction, 0 to 1", "higher"),
                                ("Consistency", "fraction, 0 to 1", "higher"), ("P_obstacle", "fraction, 0 to 1", "lower"),
                                ("Success", "fraction, 0 to 1", "higher"), ("SPL", "fraction, 0 to 1", "higher")):
        assert f"{label} — {unit}, {better} is better" in text
    for setting in ("coverage radius", "5 m", "consistency delta", "1 m", "navigation pairs", "60, seed 0",
                    "count as occupied", "inflation", "lidar", "odometry noise", "cut at 6 m"):
        assert setting in text, setting
    assert "--poses gt" in text and "--poses odom" in text
    assert "SPEC" not in report


def test_caveats(report):
    text = re.sub(r"<[^>]+>", " ", report)
    assert "bootstrap intervals of the mean over 2 scenes" in text and "too narrow" in text
    assert "appearance" in text and "same by construction" in text
    # the height sweep's zero components are marked as the worst value, not the best
    assert "only fragments are left" in text


def test_tables_do_not_break_intervals_or_names(report):
    assert re.search(r"<span class='nw ci'>\[\d\.\d+, \d\.\d+\]</span>", report)
    assert "white-space:nowrap" in report and "overflow-x:auto" in report


def test_failed_cases_are_escaped(report):
    assert "MapperError: &lt;b&gt;no frames&lt;/b&gt; &amp; nothing" in report
    assert "1 failed" in report


def test_small(tmp_path):
    # hand-made figures are tiny; what matters is that figures are re-encoded, not embedded as PNG
    path = make_results(tmp_path)
    assert "image/png" not in path.read_text()


def test_title_names_the_suite_that_holds_every_scene(report):
    from topoeval.bench.report_html import _suite_of

    assert "<title>topoeval benchmark: suite-v1</title>" in report and "<h1>topoeval benchmark: suite-v1</h1>" in report
    assert _suite_of(["v2-house-01", "v2-house-03"]) == "suite-v2"
    assert _suite_of(["apartment-1", "v2-house-01"]) == "" and _suite_of([]) == ""
