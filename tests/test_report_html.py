"""``report.html``: the page's HTML (pure Python) and the page in headless Chromium.

The browser tests run ``tests/js/render_report.mjs`` (playwright-core driving the system
Chromium, no network): no JavaScript error, no request but file://, the 3D view not blank,
and the picture changes when the fold angle moves (through ``window.fabgen`` and through the
slider). Needs ``node``, ``npm ci --prefix tests/js`` and Chromium (``apt-get install
chromium``; another binary with ``FABGEN_CHROMIUM``). Skipped locally without them; an error
when the ``CI`` environment variable is set (CI must never skip).
"""

from __future__ import annotations

import copy
import html
import json
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from fabgen.cli import main
from fabgen.config import load_config
from fabgen.export.html import CHECKS, report_html, viewer_data, write_report_html
from fabgen.export.html import _sci as _sci_of
from fabgen.export.viewer_data import _counts, _rounded, read_page_data
from fabgen.pipeline import sampled_curve

ROOT = Path(__file__).resolve().parents[1]
JS_DIR = ROOT / "tests" / "js"
SCRIPT = JS_DIR / "render_report.mjs"
PW_PACKAGE = JS_DIR / "node_modules" / "playwright-core" / "package.json"
CASES = ("helix_strip", "helix_cylinder")

MIN_DIFFER = 0.02  # share of view pixels that must change when the fold angle moves
MIN_INK = 0.01  # share of view pixels that must differ from the background


def _sweep(doc: dict) -> dict:
    """A made-up interference sweep: clearance falls below zero near fully folded."""
    angles = [f["fabgen:fold_angle"] for f in doc["file_frames"][1:]]
    n = len(doc["faces_vertices"])
    clearance = [8.0 * (1 - (a / 170.0) ** 3) for a in angles]
    pairs = [[k, 2, n - 3] for k, c in enumerate(clearance) if c <= 0]
    return {
        "states_deg": angles,
        "min_clearance_mm": clearance,
        "collision_free_range_deg": [angles[0], 168.0],
        "colliding_pairs": pairs,
    }


class Built:
    """One config built by ``fabgen make``, with the inputs of ``report_html``."""

    def __init__(self, name: str, out: Path) -> None:
        cfg = ROOT / "configs" / f"{name}.yaml"
        # no thick-panel outputs, so no interference sweep: the tests add made-up ones
        assert main(["make", str(cfg), "-o", str(out), "-q", "--formats", "fold,svg,json"]) == 0
        self.dir = out
        self.doc = json.loads((out / f"{name}.fold").read_text(encoding="utf-8"))
        self.report = json.loads((out / "report.json").read_text(encoding="utf-8"))
        self.svg = (out / f"{name}_cp.svg").read_text(encoding="utf-8")
        self.config = cfg.read_text(encoding="utf-8")
        self.curve = sampled_curve(load_config(cfg)).points.tolist()
        self.files = sorted({p.name for p in out.iterdir()} | {"report.html"})

    def page(self, report: dict | None = None, **kw) -> str:
        args = dict(curve=self.curve) | kw
        rep = self.report if report is None else report
        return report_html(self.doc, rep, self.svg, self.config, self.files, **args)


@pytest.fixture(scope="module", params=CASES)
def built(request, tmp_path_factory) -> Built:
    return Built(request.param, tmp_path_factory.mktemp(request.param))


class Page(HTMLParser):
    """Tags, attributes, ids and the text of script blocks of an HTML document."""

    def __init__(self, text: str) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.stack: list[str] = []
        self.scripts: dict[str, str] = {}
        self._script: str | None = None
        self.feed(text)
        self.close()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append((tag, a))
        if tag == "script":
            self._script = a.get("id") or f"script{len(self.scripts)}"
            self.scripts[self._script] = ""

    def handle_endtag(self, tag):
        if tag == "script":
            self._script = None

    def handle_data(self, data):
        if self._script is not None:
            self.scripts[self._script] += data

    def ids(self) -> set[str]:
        return {a["id"] for _, a in self.tags if a.get("id")}


# ---------------------------------------------------------------------------------------------
# the HTML


def test_page_parses_and_has_every_part(built):
    text = built.page()
    assert text.startswith("<!DOCTYPE html>")
    page = Page(text)
    ids = page.ids()
    for part in (
        "fg-canvas",
        "fg-slider",
        "fg-play",
        "fg-designed",
        "fg-checks",
        "fg-files",
        "fg-config",
        "fg-cp",
        "fabgen-data",
        "fg-no-sweep",
    ):
        assert part in ids, part
    assert [t for t, _ in page.tags].count("canvas") == 1
    data = read_page_data(text)
    assert data["angles"] == sorted(data["angles"])
    assert data["designedAngle"] == pytest.approx(built.report["fold_angle_deg"], abs=1e-6)
    assert len(data["states"]) == len(built.doc["file_frames"])
    assert "window.fabgen" in page.scripts["script1"]
    assert "no interference sweep in this build" in text


def test_checks_table_shows_the_report(built):
    text = built.page()
    rows = dict(re.findall(r'<tr data-key="([^"]+)">(.*?)</tr>', text))
    assert ">1<" in rows["dof"] and "pass" in rows["dof"]
    for key, *_ in CHECKS:
        if key in built.report:
            assert f"{built.report[key]:.2e}" in rows[key], key
            assert "pass" in rows[key]
    if "max_glue_gap_mm" not in built.report:
        assert "n/a" in rows["max_glue_gap_mm"]
    assert ("all checks passed" in text) == built.report["checks_passed"]


def test_failed_check_and_given_tolerances(built):
    report = copy.deepcopy(built.report)
    report["max_isometry_error"] = 1e-3
    report["checks_passed"] = False
    report["warnings"] = ["max_isometry_error = 0.001 exceeds its tolerance 1e-09"]
    text = built.page(report)
    rows = dict(re.findall(r'<tr data-key="([^"]+)">(.*?)</tr>', text))
    assert "fail" in rows["max_isometry_error"] and "checks failed" in text
    assert "exceeds its tolerance" in text
    report["tolerances"] = {"max_isometry_error": 1e-2}
    rows = dict(re.findall(r'<tr data-key="([^"]+)">(.*?)</tr>', built.page(report)))
    assert "pass" in rows["max_isometry_error"] and "1.00e-02" in rows["max_isometry_error"]


def test_svg_config_and_files_are_inlined(built):
    text = built.page()
    body = built.svg.split("?>", 1)[1].strip()
    assert body in text  # the whole drawing, legend and scale bar included
    assert text.count("<svg") == 1 and 'id="scale-bar"' in text
    pre = re.search(r'<pre id="fg-config">(.*?)</pre>', text, re.S).group(1)
    assert html.unescape(pre) == built.config
    links = [a["href"] for t, a in Page(text).tags if t == "a"]
    assert links == built.files


def test_no_external_resources(built):
    text = built.page(built.report | {"interference": _sweep(built.doc)})
    for _, attrs in Page(text).tags:
        for name in ("src", "href", "xlink:href", "action", "data", "poster"):
            value = (attrs.get(name) or "").strip().lower()
            assert not re.match(r"^(https?:)?//", value), (name, value)
    assert not re.search(r"url\(\s*['\"]?(https?:)?//", text, re.I)
    assert "@import" not in text
    assert not re.search(r"\bfetch\(|XMLHttpRequest|\bimport\(", text)


def test_deterministic(built):
    first = built.page()
    assert built.page() == first
    again = report_html(
        copy.deepcopy(built.doc),
        copy.deepcopy(built.report),
        built.svg,
        built.config,
        list(built.files),
        curve=copy.deepcopy(built.curve),
    )
    assert again == first
    assert "<script>" in first and "\r" not in first


def test_data_is_rounded_and_the_curve_is_carried(built):
    data = viewer_data(built.doc, built.report, built.curve)
    states = np.array(data["states"], dtype=float)
    assert np.allclose(states, np.round(states, 4), atol=0, rtol=0)
    designed = np.array(built.doc["file_frames"][0]["vertices_coords"]).ravel()
    assert np.abs(states[data["designedIndex"]] - designed).max() <= 5e-5
    curve = np.array(data["curve"][data["designedIndex"]]).reshape(-1, 3)
    assert np.abs(curve - np.array(built.curve)).max() <= 1e-4  # on the input in the design
    assert curve.ravel().tolist() == [round(x, 4) for x in np.ravel(built.curve)]  # exactly
    assert len(data["curve"]) == len(states)
    assert viewer_data(built.doc, built.report)["curve"] is None
    doc = copy.deepcopy(built.doc)  # a motion state at the designed angle: the designed one
    doc["file_frames"][1]["fabgen:fold_angle"] = doc["file_frames"][0]["fabgen:fold_angle"]
    merged = viewer_data(doc, built.report)
    assert len(merged["states"]) == len(states) - 1
    assert merged["states"][merged["designedIndex"]] == data["states"][data["designedIndex"]]


def test_rounding_is_pythons():
    """The page's numbers are Python's ``round``, also within round-off of a half-way point,
    where scaling by 1e4 first (``np.round``) can tip them the other way."""
    rng = np.random.default_rng(5)
    ties = rng.integers(-(10**7), 10**7, 4000) / 1e4 + 5e-5  # just off or on x.xxxx5
    x = np.concatenate(
        [ties, rng.normal(0, 300, 4000), rng.integers(-99, 99, 200) / 32, [0.0, -0.0, -4e-5]]
    )
    got = _rounded(x, 4).tolist()
    expected = [round(float(v), 4) + 0.0 for v in x]
    assert [repr(v) for v in got] == [repr(v) for v in expected]
    # the page's counts of 1e-4 mm: k / 1e4 (as the viewer divides) is the same double
    assert [repr(v) for v in (_counts(x, 4) / 1e4 + 0.0).tolist()] == [repr(v) for v in expected]
    assert (np.round(x, 4) != np.array(expected)).any()  # the case the fallback is for


def test_interference_section(built):
    sweep = _sweep(built.doc)
    text = built.page(built.report | {"interference": sweep})
    assert "no interference sweep" not in text
    assert 'id="fg-clearance"' in text and 'class="fg-free"' in text
    assert "fg-plot-cursor" in text
    data = read_page_data(text)
    colliding = data["interference"]["collidingStates"]
    assert colliding and all(sweep["min_clearance_mm"][k] <= 0 for k in colliding)
    rows = dict(re.findall(r'<tr data-key="([^"]+)">(.*?)</tr>', text))
    assert "pass" in rows["interference"]  # the designed state lies in the free range


def test_minimal_inputs(built):
    doc = {k: v for k, v in built.doc.items() if k not in ("fabgen:face_sheet", "fabgen:glue")}
    report = {"dof": 1, "checks_passed": True, "warnings": []}
    text = report_html(doc, report, "<svg viewBox='0 0 1 1'></svg>", "", [])
    data = read_page_data(text)
    assert data["sheetCount"] == 1 and data["curve"] is None


@pytest.mark.parametrize(
    "dof, where, shown, verdict",
    [(None, 1.0, "undetermined", "fail"), (1, 90.0, ">1<", "pass"), (2, 1.0, ">2<", "fail")],
)
def test_the_dof_row_says_where_it_was_counted(built, dof, where, shown, verdict):
    report = {"dof": dof, "dof_fold_angle_deg": where, "fold_angle_deg": 1.0, "warnings": []}
    text = report_html(built.doc, report, "<svg viewBox='0 0 1 1'></svg>", "", [])
    row = dict(re.findall(r'<tr data-key="([^"]+)">(.*?)</tr>', text))["dof"]
    assert shown in row and verdict in row
    assert ("counted at the 90 deg frame" in row) == (where == 90.0)


# ---------------------------------------------------------------------------------------------
# the page in a browser


def _need(missing: list[str]) -> None:
    if missing:
        why = "; ".join(missing)
        if os.environ.get("CI"):
            pytest.fail(f"CI must not skip the report page checks: {why}", pytrace=False)
        pytest.skip(why)


@pytest.fixture(scope="session")
def browser() -> tuple[str, str]:
    """``(node, chromium)``, with playwright-core installed in tests/js."""
    node = shutil.which("node")
    chromium = os.environ.get("FABGEN_CHROMIUM") or next(
        (p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p),
        None,
    )
    missing = []
    if node is None:
        missing.append("node is not on PATH")
    if chromium is None:
        missing.append("no chromium (apt-get install chromium, or set FABGEN_CHROMIUM)")
    if not PW_PACKAGE.is_file():
        missing.append(f"{PW_PACKAGE.relative_to(ROOT)} is missing (npm ci --prefix tests/js)")
    _need(missing)
    pinned = json.loads((JS_DIR / "package.json").read_text())["devDependencies"]
    installed = json.loads(PW_PACKAGE.read_text())["version"]
    if installed != pinned["playwright-core"]:
        _need([f"playwright-core {installed} installed, {pinned['playwright-core']} pinned"])
    return node, chromium


@pytest.mark.parametrize("sweep", [False, True], ids=["no-sweep", "sweep"])
def test_page_in_chromium(built, browser, sweep, tmp_path):
    node, chromium = browser
    report = built.report | {"interference": _sweep(built.doc)} if sweep else built.report
    page = tmp_path / "report.html"
    page.write_text(built.page(report), encoding="utf-8")
    proc = subprocess.run(
        [node, str(SCRIPT), str(page), str(tmp_path / "shots"), chromium],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    assert proc.returncode == 0, f"render_report.mjs exit {proc.returncode}:\n{proc.stderr}"
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    assert r["pageErrors"] == [] and r["consoleErrors"] == []
    assert r["blocked"] == []
    assert r["requests"] and all(u.startswith("file://") for u in r["requests"])
    api = r["api"]
    assert api["ready"] is True and api["statesCount"] == len(built.doc["file_frames"])
    assert api["angle"] == pytest.approx(built.report["fold_angle_deg"], abs=1e-6)
    lo, hi = api["slider"]
    assert r["setTo"] == pytest.approx(lo + 0.1 * (hi - lo), abs=0.2)
    assert r["sliderTo"] == pytest.approx(lo + 0.9 * (hi - lo), abs=0.2)
    assert r["afterPlay"] != r["sliderTo"]  # play moved the fold
    for pair in ("ab", "bc", "cd"):  # designed -> flat -> folded -> orbited and zoomed
        assert r[pair]["sameSize"] and r[pair]["differFraction"] > MIN_DIFFER, (pair, r[pair])
    assert r["ab"]["inkA"] > MIN_INK and r["ab"]["inkB"] > MIN_INK and r["bc"]["inkB"] > MIN_INK
    assert r["ab"]["coloursA"] > 50  # shaded panels, not a flat fill
    marks = r["marks"]
    assert marks["designed"] == 1 and marks["ticks"] == api["statesCount"]
    if sweep:  # collisions on the slider track and the colliding panels highlighted
        assert marks["hit"] > 0 and marks["free"] == 1 and r["highlighted"] > 50
    else:
        assert marks["hit"] == 0 and marks["free"] == 0 and r["highlighted"] == 0
    for shot in ("page.png", "view_a.png", "view_b.png", "view_c.png", "view_d.png"):
        assert (tmp_path / "shots" / shot).stat().st_size > 1000


def test_make_writes_the_page_with_its_real_sweep(browser, tmp_path):
    """The page ``fabgen make`` writes, with the interference sweep of the thick panels."""
    node, chromium = browser
    out = tmp_path / "out"
    cfg = ROOT / "configs" / "helix_zigzag.yaml"
    assert main(["make", str(cfg), "-o", str(out), "-q", "--formats", "fold,svg,json,html"]) == 0
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert report["interference"]["states_deg"] and report["collision_free_range_deg"]
    page = out / "report.html"
    text = page.read_text(encoding="utf-8")
    assert "no interference sweep" not in text and "helix_zigzag.fold" in text
    # the tolerance the pairs were judged by, scaled with the boards, is stated on the page
    sweep = report["interference"]
    thickness = load_config(cfg).config.fabrication.thickness
    assert sweep["contact_tolerance_mm3"] == pytest.approx((thickness / 30) ** 3, rel=1e-12)
    assert f"contact tolerance {_sci_of(sweep['contact_tolerance_mm3'])} mm³" in text
    assert sweep["contact_tolerance_rule"] in html.unescape(text)
    proc = subprocess.run(
        [node, str(SCRIPT), str(page), str(tmp_path / "shots"), chromium],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    assert r["pageErrors"] == [] and r["consoleErrors"] == [] and r["blocked"] == []
    assert r["marks"]["hit"] > 0 and r["marks"]["free"] == 1  # the zig-zag collides past 155


def _badge(text: str) -> str:
    return re.search(r'id="fg-status">([^<]*)<', text).group(1)


def test_the_badge_never_contradicts_a_row(built):
    """Made-up sweeps and verdicts: the badge is green only where every row passed, the
    geometry passed and the design is buildable."""
    doc = built.doc
    angles = [f["fabgen:fold_angle"] for f in doc["file_frames"][1:]]
    designed = built.report["fold_angle_deg"]
    for free, buildable in (
        ([angles[0], angles[-1]], True),
        ([angles[0], designed - 5.0], False),  # the designed state collides
        (None, False),
    ):
        report = copy.deepcopy(built.report)
        report["interference"] = dict(_sweep(doc), collision_free_range_deg=free)
        report["buildable"] = buildable
        report["fabrication_problems"] = [] if buildable else ["fabrication.thickness: collide"]
        text = built.page(report)
        rows = dict(re.findall(r'<tr data-key="([^"]+)">(.*?)</tr>', text))
        failed = [k for k, row in rows.items() if "fg-fail" in row]
        assert ("interference" in failed) is not buildable
        if failed:
            assert _badge(text) != "all checks passed", failed
        else:
            assert _badge(text) == "all checks passed"
        if not buildable:
            assert _badge(text).startswith("not buildable")
            assert 'id="fg-problems"' in text and "fabrication.thickness: collide" in text


def test_a_colliding_design_is_not_badged_as_passed(tmp_path: Path):
    config = tmp_path / "thick.yaml"
    config.write_text(
        "curve: {type: helix, radius: 50, pitch: 60, turns: 0.6, samples: 24}\n"
        "pattern: {type: tessellation, strips_left: [6, 6], strips_right: [6], fold_angle: 90}\n"
        "fabrication: {thickness: 6}\n",
        encoding="utf-8",
    )
    assert main(["make", str(config), "-o", str(tmp_path / "o"), "-q", "--formats", "html"]) == 0
    text = (tmp_path / "o" / "report.html").read_text(encoding="utf-8")
    assert _badge(text) == "not buildable: the panels collide"
    rows = dict(re.findall(r'<tr data-key="([^"]+)">(.*?)</tr>', text))
    assert "fg-fail" in rows["interference"]
    assert "6 mm panels collide in the designed state" in text


def _page_blob(text: str) -> str:
    return re.search(
        r'<script type="application/json" id="fabgen-data">(.*?)</script>', text, re.S
    )[1]


def test_the_page_data_reads_back_as_viewer_data(built, tmp_path):
    """The page's data, packed blocks decoded, is :func:`viewer_data` exactly (coordinates
    rounded as Python's ``round``), from the FOLD text as from the lean document; the rest
    is sorted compact JSON; the streamed page is the same bytes."""
    from fabgen.verify import read_fold_arrays

    rng = np.random.default_rng(3)
    panels = rng.normal(0, 50, (len(built.doc["faces_vertices"]), 8, 3))
    report = built.report | {"interference": _sweep(built.doc)}
    text = built.page(report, panels=panels)
    data = read_page_data(text)
    assert data == viewer_data(built.doc, report, built.curve, panels)
    assert data["interference"]["pairs"] == report["interference"]["colliding_pairs"]
    assert data["faces"] == built.doc["faces_vertices"]
    blob = _page_blob(text)
    assert "<" not in blob and '"packed":"i4","scale":10000' in blob
    plain = blob.replace("\\u003c", "<").replace("\\u003e", ">").replace("\\u0026", "&")
    assert json.dumps(json.loads(blob), separators=(",", ":"), sort_keys=True) == plain
    lean = read_fold_arrays(json.dumps(built.doc))
    assert built.page(report, panels=panels) == text
    assert report_html(lean, report, built.svg, built.config, built.files, curve=built.curve,
                       panels=panels) == text  # fmt: skip
    path = tmp_path / "report.html"
    write_report_html(path, built.doc, report, built.svg, built.config, built.files,
                      curve=built.curve, panels=panels)  # fmt: skip
    assert path.read_text(encoding="utf-8") == text


def test_far_coordinates_are_packed_as_float64_and_nan_is_refused(built, tmp_path):
    """Counts of 1e-4 mm that would not fit an int32 (beyond 214 m) go in as float64, the
    same rounded values; a NaN is an error, and no page is left behind."""
    doc = copy.deepcopy(built.doc)
    for frame in doc["file_frames"]:
        frame["vertices_coords"] = [[x + 3e5, y, z] for x, y, z in frame["vertices_coords"]]
    text = report_html(doc, built.report, "<svg/>", "", [])
    assert '"packed":"f8","scale":1' in _page_blob(text)
    data = read_page_data(text)
    assert data == viewer_data(doc, built.report)
    assert min(data["states"][0][0::3]) > 2e5  # x of every vertex
    doc["file_frames"][1]["vertices_coords"][0][0] = float("nan")
    path = tmp_path / "report.html"
    with pytest.raises(ValueError):
        write_report_html(path, doc, built.report, "<svg/>", "", [])
    assert not path.exists()
