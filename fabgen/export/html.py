"""``report.html``: one self-contained page for the designer (no network, everything inlined).

The page shows the crease pattern (the SVG, inlined), the folding motion in an interactive
3D view (``viewer.js``, plain JavaScript on a 2D canvas), the interference sweep when the
report has one, the checks table, links to the files written and the config. The geometry
goes into the page as one JSON object (``<script type="application/json" id="fabgen-data">``)
whose large arrays are packed blocks (:mod:`fabgen.export.viewer_data`), coordinates rounded
to 1e-4 mm. The output depends only on the inputs: same input, same bytes.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from html import escape
from importlib.resources import files as package_files
from pathlib import Path
from typing import Any
from urllib.parse import quote

import numpy as np

from fabgen.atomic import open_output
from fabgen.export.html_plot import clearance_svg
from fabgen.export.html_style import CSS
from fabgen.export.viewer_data import data_json_pieces, viewer_arrays, viewer_data
from fabgen.palette import COLLISION_COLOR, PALETTE_RGB8, back_tint, css_hex

__all__ = ["CHECKS", "report_html", "viewer_data", "write_report_html"]

#: Rows of the checks table: report key, label, what it means, unit ("", "deg" or "mm").
CHECKS: tuple[tuple[str, str, str, str], ...] = (
    ("max_kawasaki_error_deg", "Kawasaki", "flat-foldable vertices", "deg"),
    ("max_isometry_error", "Isometry", "panels keep their shape", ""),
    ("max_planarity_error_mm", "Planarity", "panels stay flat", "mm"),
    ("max_closure_error_mm", "Closure", "vertex loops close in every state", "mm"),
    ("max_glue_gap_mm", "Glue gap", "glued sheets stay joined", "mm"),
)

_DEFAULT_TOL = 1e-9  # as fabgen.verify.TOLERANCES; mm figures are scaled by the model size


def report_html(
    doc: dict[str, Any],
    report: dict[str, Any],
    svg: str,
    config_text: str,
    files: list[str],
    *,
    curve: np.ndarray | list[list[float]] | None = None,
    panels: np.ndarray | None = None,
) -> str:
    """The report page of one build as a self-contained HTML document.

    Args:
        doc: the FOLD document as read back with ``json`` (or
            :func:`fabgen.verify.read_fold_arrays`).
        report: the ``report.json`` figures; ``report["interference"]`` (optional) is the
            sweep ``{"states_deg", "min_clearance_mm", "collision_free_range_deg",
            "colliding_pairs": [[state_index, face_a, face_b], ...]}``;
            ``report["tolerances"]`` (optional) maps a figure to its limit in the figure's
            own unit (mm limits already scaled); otherwise 1e-9, times the model size for mm.
        svg: the crease-pattern SVG document, inlined.
        config_text: the YAML config, shown as written.
        files: names of the files written, linked relative to the page.
        curve: the input curve ``(k, 3)`` in the designed state's coordinates, drawn in red.
        panels: the thick panels as made ``(f, 8, 3)``, mm, crease-pattern coordinates
            (:attr:`fabgen.fabrication.panels.PanelSolids.vertices`): the view can show them.
    """
    pieces = _page_pieces(doc, report, svg, config_text, files, curve=curve, panels=panels)
    return "".join(pieces)


def write_report_html(path: Path, *args: Any, **kwargs: Any) -> None:
    """Write :func:`report_html`'s page (the same arguments after ``path``), streamed."""
    path = Path(path)
    try:
        with open_output(path, "w") as f:
            f.writelines(_page_pieces(*args, **kwargs))
    except BaseException:
        path.unlink(missing_ok=True)  # no half-written page
        raise


def _page_pieces(
    doc: dict[str, Any],
    report: dict[str, Any],
    svg: str,
    config_text: str,
    files: list[str],
    *,
    curve: np.ndarray | list[list[float]] | None = None,
    panels: np.ndarray | None = None,
) -> Iterator[str]:
    """The page's text in pieces, the data's packed blocks a piece at a time."""
    data = viewer_arrays(doc, report, curve, panels, pack_ahead=True)
    name = data["name"] or "fabgen design"
    script = package_files("fabgen.export").joinpath("viewer.js").read_text(encoding="utf-8")
    if "</script" in script.lower():
        raise ValueError("viewer.js must not contain '</script'")
    checks, rows_ok = _checks_section(doc, report)
    status, passed = _status(report, rows_ok)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{escape(name)} · fabgen report</title>",
        f"<style>{CSS}</style>",
        "</head>",
        "<body>",
        '<header class="fg-head">',
        f'<div><h1>{escape(name)}</h1><p class="fg-sub">{escape(_subtitle(doc, report))}</p></div>',
        f'<span class="fg-pill {"fg-ok" if passed else "fg-bad"}" id="fg-status">'
        f"{escape(status)}</span>",
        "</header>",
        _problems(report.get("fabrication_problems", [])),
        _warnings(report.get("warnings", [])),
        '<main class="fg-grid">',
        '<div class="fg-col">',
        _viewer_section(data),
        _interference_section(data, report),
        "</div>",
        '<div class="fg-col">',
        _cp_section(svg),
        checks,
        "</div>",
        _files_section(files, config_text),
        "</main>",
        '<script type="application/json" id="fabgen-data">',
    ]
    yield "\n".join(p for p in parts if p)
    yield from data_json_pieces(data)
    yield f"</script>\n<script>{script}</script>\n</body>\n</html>\n"


# ---------------------------------------------------------------------------------------------
# sections


def _subtitle(doc: dict[str, Any], report: dict[str, Any]) -> str:
    bits = []
    if report.get("pattern"):
        bits.append(f"{report['pattern']} pattern")
    for key, word in (("panels", "panels"), ("vertices", "vertices"), ("sheets", "sheet(s)")):
        if key in report:
            bits.append(f"{report[key]} {word}")
    if "fold_angle_deg" in report:
        bits.append(f"designed at {_num(report['fold_angle_deg'], 4)}°")
    if "motion_range_deg" in report:
        lo, hi = report["motion_range_deg"]
        bits.append(f"motion {_num(lo, 4)}–{_num(hi, 4)}°")
    if doc.get("file_creator"):
        bits.append(str(doc["file_creator"]))
    return " · ".join(bits)


def _num(x: float, digits: int = 3) -> str:
    return f"{float(x):.{digits}g}"


def _sci(x: float) -> str:
    return "0" if x == 0 else f"{float(x):.2e}"


def _status(report: dict[str, Any], rows_ok: bool) -> tuple[str, bool]:
    """The badge: what it says, and whether it is green. It is green only where the
    geometry's checks passed, every row below passed and the design is buildable."""
    if not report.get("checks_passed", False):
        return "checks failed", False
    if report.get("buildable") is False:
        return "not buildable: the panels collide", False
    if not rows_ok:
        return "checks failed", False
    return "all checks passed", True


def _problems(problems: list[str]) -> str:
    if not problems:
        return ""
    items = "".join(f"<li>{escape(str(p))}</li>" for p in problems)
    return (
        f'<section class="fg-warn" id="fg-problems"><h2>Not buildable</h2><ul>{items}</ul>'
        "</section>"
    )


def _warnings(warnings: list[str]) -> str:
    if not warnings:
        return ""
    items = "".join(f"<li>{escape(str(w))}</li>" for w in warnings)
    return f'<section class="fg-warn" id="fg-warnings"><h2>Warnings</h2><ul>{items}</ul></section>'


def _viewer_section(data: dict[str, Any]) -> str:
    palette = "".join(
        f'<span class="fg-key"><i style="background:{_sheet_css(s, False)}"></i>'
        f'<i style="background:{_sheet_css(s, True)}"></i>sheet {s + 1}</span>'
        for s in range(min(data["sheetCount"], len(PALETTE_RGB8)))
    )
    more = (
        '<span class="fg-note">(colours repeat)</span>'
        if data["sheetCount"] > len(PALETTE_RGB8)
        else ""
    )
    extras = (
        '<span class="fg-key"><i class="fg-line"></i>input curve</span>' if data["curve"] else ""
    )
    if data["interference"]:
        hit = css_hex(COLLISION_COLOR)
        extras += f'<span class="fg-key"><i style="background:{hit}"></i>colliding panels</span>'
    lo, hi = data["angles"][0], data["angles"][-1]
    return f"""<section class="fg-card fg-viewer">
<h2>Folding motion</h2>
<div class="fg-stage"><canvas id="fg-canvas" aria-label="3D view of the folding motion"></canvas>
<div class="fg-hint">drag to orbit · shift-drag to pan · wheel to zoom · double-click to reset</div>
<div class="fg-readout" id="fg-readout"></div></div>
<div class="fg-controls">
<button type="button" id="fg-play" class="fg-btn fg-primary">▶ Play</button>
<button type="button" id="fg-prev" class="fg-btn" title="previous stored state">◀</button>
<div class="fg-slider"><input type="range" id="fg-slider" min="{lo}" max="{hi}" step="0.1"
 value="{data["designedAngle"]}" aria-label="crease fold angle, degrees">
<div class="fg-marks" id="fg-marks"></div></div>
<button type="button" id="fg-next" class="fg-btn" title="next stored state">▶</button>
<button type="button" id="fg-designed" class="fg-btn">designed</button>
</div>
<div class="fg-legend"><span class="fg-note">panels, front | back:</span>
{palette}{more}{extras}</div>
{_viewer_toggles(data)}
</section>"""


def _viewer_toggles(data: dict[str, Any]) -> str:
    """Mountain/valley colours, the thick panels (when the page has them), the STL button."""
    thick = (
        '<label><input type="checkbox" id="fg-thick"><span>thick panels</span></label>'
        if data["panels"]
        else '<label title="no thick panels in this build"><input type="checkbox" '
        'id="fg-thick" disabled><span>thick panels</span></label>'
    )
    return (
        '<div class="fg-toggles"><label><input type="checkbox" id="fg-mv"><span>mountain / '
        'valley</span></label><span class="fg-key"><i class="fg-mtn"></i>mountain</span>'
        f'<span class="fg-key"><i class="fg-vly"></i>valley</span>{thick}'
        '<button type="button" id="fg-stl" class="fg-btn" title="binary STL in mm: the thin '
        'panels, or the thick ones when shown">STL of this state</button></div>'
    )


def _cp_section(svg: str) -> str:
    body = re.sub(r"^\s*<\?xml[^>]*\?>\s*", "", svg)
    body = re.sub(r"^\s*<!DOCTYPE[^>]*>\s*", "", body)
    return (
        '<section class="fg-card fg-cp"><h2>Crease pattern <small>1:1 in mm</small></h2>'
        f'<div class="fg-cp-svg" id="fg-cp">{body.strip()}</div></section>'
    )


def _interference_section(data: dict[str, Any], report: dict[str, Any]) -> str:
    sweep = data["interference"]
    head = '<section class="fg-card fg-plot"><h2>Interference</h2>'
    if sweep is None:
        return (
            head + '<p class="fg-muted" id="fg-no-sweep">no interference sweep in this build</p>'
            "</section>"
        )
    free = sweep["freeRangeDeg"]
    text = (
        f"collision-free from {_num(free[0], 4)}° to {_num(free[1], 4)}°"
        if free
        else "no collision-free range"
    )
    n = len(sweep["collidingStates"])
    text += f"; panels collide in {n} of {len(sweep['statesDeg'])} swept states"
    judged = report.get("interference") or {}
    if "contact_tolerance_mm3" in judged:  # the pairs were judged with it: say so beside them
        tol, rule = judged["contact_tolerance_mm3"], judged.get("contact_tolerance_rule")
        text += f"; contact tolerance {_sci(float(tol))} mm³" + (f": {rule}" if rule else "")
    return head + f"<p>{escape(text)}</p>{clearance_svg(data)}</section>"


def _model_size(doc: dict[str, Any]) -> float:
    v = np.asarray(doc["file_frames"][0]["vertices_coords"], dtype=float)
    return float(np.ptp(v, axis=0).max()) if v.size else 0.0


def _checks_section(doc: dict[str, Any], report: dict[str, Any]) -> tuple[str, bool]:
    """The checks table, and whether no row of it failed."""
    size = _model_size(doc)
    given = report.get("tolerances") or {}
    rows = []
    if "dof" in report:
        rows.append(_dof_row(report))
    for key, label, what, unit in CHECKS:
        suffix = f" {unit}" if unit else ""
        if key not in report:
            if key == "max_glue_gap_mm":
                rows.append(_row(key, label, "one sheet: nothing glued", "—", "", None))
            continue
        value = float(report[key])
        if key in given:
            limit = float(given[key])
        else:
            limit = _DEFAULT_TOL * size if unit == "mm" else _DEFAULT_TOL
        rows.append(
            _row(key, label, what, _sci(value) + suffix, f"≤ {_sci(limit)}{suffix}", value <= limit)
        )
    sweep = report.get("interference")
    if isinstance(sweep, dict) and "fold_angle_deg" in report:
        free = sweep.get("collision_free_range_deg")
        designed = float(report["fold_angle_deg"])
        ok = bool(free) and free[0] <= designed <= free[1]
        where = f"{_num(free[0], 4)}–{_num(free[1], 4)}°" if free else "none"
        rows.append(
            _row(
                "interference",
                "Interference",
                "designed state collision-free",
                where,
                f"∋ {_num(designed, 4)}°",
                ok,
            )
        )
    verdict = "passed" if report.get("checks_passed") else "failed"
    scaled = (
        ""
        if given
        else (
            f" Tolerances: 1e-9 for ratios and degrees, 1e-9 × the model size "
            f"({_num(size, 4)} mm) for lengths."
        )
    )
    html = (
        '<section class="fg-card fg-checks"><h2>Checks</h2>'
        '<table id="fg-checks"><thead><tr><th>check</th><th>value</th><th>tolerance</th>'
        f"<th>result</th></tr></thead><tbody>{''.join(r for r, _ in rows)}</tbody></table>"
        f'<p class="fg-muted fg-small">report.json: checks {verdict}.{escape(scaled)}</p>'
        "</section>"
    )
    return html, all(ok is not False for _, ok in rows)


def _dof_row(report: dict[str, Any]) -> tuple[str, bool | None]:
    dof, where = report["dof"], report.get("dof_fold_angle_deg")
    what = "one-degree-of-freedom mechanism"
    if where is not None and not math.isclose(where, report.get("fold_angle_deg", where)):
        what += f", counted at the {where:.4g} deg frame (the designed state is nearly singular)"
    value = "undetermined" if dof is None else str(dof)
    return _row("dof", "DOF", what, value, "= 1", dof == 1)


def _row(
    key: str, label: str, what: str, value: str, tol: str, ok: bool | None
) -> tuple[str, bool | None]:
    """A row of the checks table and its result."""
    if ok is None:
        badge = '<span class="fg-na">n/a</span>'
    else:
        badge = '<span class="fg-pass">pass</span>' if ok else '<span class="fg-fail">fail</span>'
    return (
        f'<tr data-key="{escape(key)}"><td><b>{escape(label)}</b>'
        f'<div class="fg-what">{escape(what)}</div></td><td class="fg-val">{escape(value)}</td>'
        f'<td class="fg-val">{escape(tol)}</td><td>{badge}</td></tr>'
    ), ok


#: What a written file is, by the end of its name (first match).
_FILE_KINDS: tuple[tuple[str, str], ...] = (
    (".fold", "FOLD: crease pattern, designed state and motion"),
    ("_cp.svg", "crease pattern, 1:1 in mm"),
    (".svg", "drawing"),
    (".dxf", "drawing for cutting"),
    (".stl", "mesh"),
    (".step", "solid model"),
    (".gif", "animation of the motion"),
    (".png", "picture"),
    ("report.json", "figures and warnings"),
    ("report.html", "this page"),
)


def _file_kind(name: str) -> str:
    return next((what for end, what in _FILE_KINDS if name.lower().endswith(end)), "")


def _files_section(files: list[str], config_text: str) -> str:
    links = "".join(
        f'<li><a href="{escape(quote(str(n)))}">{escape(str(n))}</a>'
        f'<span class="fg-what"> {escape(_file_kind(str(n)))}</span></li>'
        for n in files
    )
    return (
        '<section class="fg-card fg-files"><div><h2>Files</h2>'
        f'<ul id="fg-files">{links}</ul></div>'
        "<div><h2>Config</h2>"
        f'<pre id="fg-config">{escape(config_text)}</pre></div></section>'
    )


# ---------------------------------------------------------------------------------------------
# look


def _sheet_css(sheet: int, back: bool) -> str:
    """CSS colour of a sheet's front or back (the palette cycled)."""
    c = PALETTE_RGB8[sheet % len(PALETTE_RGB8)]
    return css_hex(back_tint(c) if back else c)
