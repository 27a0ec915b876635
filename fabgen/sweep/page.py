"""``sweep.html``: one self-contained page of a finished sweep.

A summary (counts, the best designs with links to their ``report.html``), the Pareto
picture embedded as a data URI, and a table of every design that sorts on a click of its
header (a few lines of plain JavaScript). Every text from a config or a message is escaped.
"""

from __future__ import annotations

import base64
from html import escape
from typing import Any

from fabgen.sweep.table import BEST_DIR, cell, csv_columns

__all__ = ["sweep_html"]

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #222; }
table { border-collapse: collapse; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 2px 6px; text-align: right; white-space: nowrap; }
th { background: #f0f0f0; cursor: pointer; position: sticky; top: 0; }
tr.refused td { background: #fff6e0; } tr.failed td { background: #fde8e8; }
tr.infeasible td { color: #888; }
img { max-width: 100%; }
"""

# Sort on a click of a header; numbers as numbers, empty cells last; a second click reverses.
_SCRIPT = """
document.querySelectorAll("#designs th").forEach((th, col) => {
  th.addEventListener("click", () => {
    const body = document.querySelector("#designs tbody");
    const up = th.dataset.dir !== "up";
    document.querySelectorAll("#designs th").forEach(h => delete h.dataset.dir);
    th.dataset.dir = up ? "up" : "down";
    const key = tr => tr.children[col].textContent;
    const rows = Array.from(body.rows);
    rows.sort((a, b) => {
      const x = key(a), y = key(b);
      if (x === "" || y === "") return (x === "") - (y === "");
      const nx = Number(x), ny = Number(y);
      const c = isNaN(nx) || isNaN(ny) ? x.localeCompare(y) : nx - ny;
      return up ? c : -c;
    });
    rows.forEach(tr => body.appendChild(tr));
  });
});
"""

_TEXT = ("status", "key", "message", "hash")


def sweep_html(
    spec: Any,
    rows: list[dict[str, Any]],
    counts: dict[str, int],
    best: tuple[tuple[int, Any, str | None], ...],
    png: bytes | None,
) -> str:
    """The page of a sweep from its rows (``sweep_rows``), counts, best designs
    (``make_best``) and the Pareto picture's PNG bytes (None: no picture)."""
    columns = [c for c in csv_columns(spec) if c != "hash"] + ["time_s", "hash"]
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{escape(spec.name)}: sweep</title>",
        f"<style>{_STYLE}{_text_columns_css(columns)}</style></head><body>",
        f"<h1>Sweep {escape(spec.name)}</h1>",
        _summary(spec, rows, counts),
        _best_list(spec, rows, best, BEST_DIR),
    ]
    if png is not None:
        data = base64.b64encode(png).decode("ascii")
        alt = f"{spec.plot[0].figure} against {spec.plot[1].figure}"
        parts.append(f'<p><img src="data:image/png;base64,{data}" alt="{escape(alt)}"></p>')
    parts.append("<p>Click a column header to sort.</p>")
    parts.append('<table id="designs"><thead><tr>')
    parts += [f"<th>{escape(c)}</th>" for c in columns]
    parts.append("</tr></thead><tbody>")
    parts += [_row(row, columns) for row in rows]
    parts.append(f"</tbody></table><script>{_SCRIPT}</script></body></html>\n")
    return "\n".join(parts)


def _text_columns_css(columns: list[str]) -> str:
    """Text columns left-aligned and wrapped (by position: no class on every cell)."""
    where = [f"#designs td:nth-child({i + 1})" for i, c in enumerate(columns) if c in _TEXT]
    return ", ".join(where) + " { text-align: left; white-space: normal; max-width: 30em; }\n"


def _summary(spec: Any, rows: list[dict[str, Any]], counts: dict[str, int]) -> str:
    feasible = sum(bool(r["feasible"]) for r in rows)
    items = [
        f"{len(rows)} designs of {escape(str(spec.path))}: {counts['built']} built, "
        f"{counts['refused']} refused, {counts['failed']} failed; {feasible} feasible",
        f"parameters: {escape(', '.join(spec.parameters))}",
    ]
    if spec.objective is not None:
        way = "maximize" if spec.objective.maximize else "minimize"
        items.append(f"objective: {way} {escape(spec.objective.figure)}")
    items += [f"constraint: {escape(_constraint_text(c))}" for c in spec.constraints]
    times = sorted(r["time_s"] for r in rows if r["time_s"] is not None)
    if times:
        items.append(
            f"time per design: median {times[len(times) // 2]:.3g} s, longest "
            f"{times[-1]:.3g} s, {sum(times):.4g} s in all (worker time, this and earlier runs)"
        )
    return "<ul>" + "".join(f"<li>{item}</li>" for item in items) + "</ul>"


_OPS = {"at_least": ">=", "at_most": "<=", "equals": "="}


def _constraint_text(constraint: Any) -> str:
    op = _OPS.get(constraint.op, constraint.op)
    return f"{constraint.figure} {op} {cell(constraint.value)}"


def _best_list(spec: Any, rows: list[dict[str, Any]], best: tuple, best_dir: str) -> str:
    """The best designs, each linked to its report.html (or why it was not made)."""
    if not best:
        return "<p>No feasible design.</p>"
    items = []
    for index, folder, why in best:
        values = ", ".join(f"{p} = {spec.designs[index][p]!r}" for p in spec.parameters)
        goal = spec.objective
        score = "" if goal is None else f", {goal.figure} {cell(rows[index][goal.figure])}"
        text = f"design {index} ({escape(values + score)})"
        if folder is None:
            items.append(f"<li>{text}: not made: {escape(why or '')}</li>")
            continue
        page = "report.html" if (folder / "report.html").is_file() else ""  # html not made
        href = f"{best_dir}/{folder.name}/{page}"
        link = f'<a href="{escape(href)}">{escape(best_dir + "/" + folder.name)}</a>'
        items.append(f"<li>{text}: {link}</li>")
    return "<h2>Best designs</h2><ol>" + "".join(items) + "</ol>"


def _row(row: dict[str, Any], columns: list[str]) -> str:
    kind = row["status"] if row["status"] != "built" else ""
    if row["status"] == "built" and not row["feasible"]:
        kind = "infeasible"
    css_row = f' class="{kind}"' if kind else ""
    # no </td>: HTML implies it, and it is a fifth of a large sweep's page
    return f"<tr{css_row}>" + "".join(f"<td>{escape(_short(row[c], c))}" for c in columns) + "</tr>"


def _short(value: Any, column: str) -> str:
    """A cell of the page: floats to 6 significant digits, times to the millisecond, the
    hash's start (the CSV has them whole), so that a large sweep's page stays small."""
    if isinstance(value, float):
        return f"{value:.3f}" if column == "time_s" else f"{value:.6g}"
    if column == "hash":  # enough to tell designs apart; the CSV has it whole
        return value[:16]
    return cell(value)
