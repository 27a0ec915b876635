"""Every citation in the code and the docs points at something that exists.

Scanned: ``fabgen/**/*.py``, ``docs/*.md``, ``README.md``, ``CONTRIBUTING.md`` and
``benchmarks/*.py``. Four rules:

(a) a path ending in ``.md`` names a file of the repository (from its root, or for a
    markdown file also from its own folder): a bare ``GEOMETRY.md`` fails;
(b) ``<file>.md §N(.M)*`` or ``<file>.md section N`` names a numbered heading of that file
    (``## N. Title``, ``### N.M Title``); in a markdown file a bare ``§N`` or ``section N``
    names its own headings;
(c) ``Tachi 2011 §N`` names a section of the paper (:data:`PAPER_SECTIONS`);
(d) the old form "seed N.N" (and "seed section N") does not appear.

A ``§N`` or ``section N`` in Python that follows no source (``x.md`` or ``Tachi 2011``) is
ambiguous and fails too. A source may list several sections: ``Tachi 2011 §4.2 and §4.3``,
``x.md §2, §3``.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: The numbered sections of T. Tachi, "One-DOF Rigid Foldable Structures from Space
#: Curves", Proceedings of the IABSE-IASS Symposium, London, 2011: its own headings (1
#: Introduction, 2 Curved Folding, 2.1 Curved Folding from a Space Curve, 2.2 Constant Angle
#: Curved Folding, 2.3 Ribbon, 3 Discrete Curved Folding, 3.1 Discrete Ribbon, 3.2 Constant
#: Angle Discrete Curved Folding, 4 Rigid Origami Structures, 4.1 Single Curve, 4.2 Planar
#: Tessellation, 4.3 Cylindrical and Cellular Structures, 5 Conclusion), as listed in
#: docs/geometry.md §11.
PAPER_SECTIONS = frozenset(
    ["1", "2", "2.1", "2.2", "2.3", "3", "3.1", "3.2", "4", "4.1", "4.2", "4.3", "5"]
)

_SECTION = r"(?:§\s*|sections?\s+)(\d+(?:\.\d+)*)"
_MORE = r"(?:(?:\s*,\s*|\s+and\s+|\s+to\s+)(?:§\s*|sections?\s+)?\d+(?:\.\d+)*)*"
# a source, then its sections; line breaks and comment marks may come between
_GAP = r"[\s#]*"
_FILE_CITE = re.compile(r"([\w./-]*\w\.md)" + _GAP + r"(" + _SECTION + _MORE + r")")
_PAPER_CITE = re.compile(
    r"Tachi" + _GAP + r"2011" + _GAP + r",?" + _GAP + r"(" + _SECTION + _MORE + r")"
)
_BARE_SECTION = re.compile(r"(?<![\w.-])(?:§\s*|sections?\s+)(\d+(?:\.\d+)*)" + _MORE)
_NUMBER = re.compile(r"\d+(?:\.\d+)*")
_MD_PATH = re.compile(r"(?<![\w/.-])([\w./-]*\w\.md)\b")
_URL = re.compile(r"https?://\S+")
_SEED = re.compile(r"\bseed\s+(?:section\s+|eq\.?\s*)?\d+(?:\.\d+)*", re.IGNORECASE)
_HEADING = re.compile(r"^#{2,6}\s+(\d+(?:\.\d+)*)\.?\s", re.MULTILINE)


def scanned_files() -> list[Path]:
    """The files whose citations are checked (those that exist)."""
    files = sorted((ROOT / "fabgen").rglob("*.py"))
    files += sorted((ROOT / "docs").glob("*.md"))
    files += [ROOT / name for name in ("README.md", "CONTRIBUTING.md") if (ROOT / name).exists()]
    files += sorted((ROOT / "benchmarks").glob("*.py"))
    return files


@cache
def headings(path: Path) -> frozenset[str]:
    """The section numbers of a markdown file's numbered headings."""
    return frozenset(_HEADING.findall(path.read_text(encoding="utf-8")))


def _where(path: Path, text: str, pos: int) -> str:
    return f"{path.relative_to(ROOT)}:{text.count(chr(10), 0, pos) + 1}"


def _resolve(name: str, path: Path) -> Path | None:
    """The file a ``.md`` mention names, or None if it names none."""
    candidates = [ROOT / name]
    if path.suffix == ".md":
        candidates.append(path.parent / name)
    for c in candidates:
        if c.is_file() and c.resolve().is_relative_to(ROOT):
            return c
    return None


def _masked(text: str) -> str:
    """The text with URLs blanked out (a URL's ``.md`` is no file of this repository)."""
    return _URL.sub(lambda m: " " * len(m.group()), text)


def path_problems(path: Path, text: str) -> list[str]:
    """Rule (a)."""
    out = []
    for m in _MD_PATH.finditer(_masked(text)):
        if _resolve(m.group(1), path) is None:
            out.append(
                f"{_where(path, text, m.start())}: {m.group(1)} is not a file of the repository"
            )
    return out


def section_problems(path: Path, text: str) -> list[str]:
    """Rules (b) and (c), and sections that follow no source."""
    text = _masked(text)
    out, cited = [], set()
    for m in _FILE_CITE.finditer(text):
        target = _resolve(m.group(1), path)
        cited.update(range(m.start(2), m.end(2)))
        if target is None:
            continue  # rule (a) reports it
        for n in _NUMBER.findall(m.group(2)):
            if n not in headings(target):
                out.append(
                    f"{_where(path, text, m.start())}: {m.group(1)} has no section {n} "
                    f"(no heading '{n}' in {target.relative_to(ROOT)})"
                )
    for m in _PAPER_CITE.finditer(text):
        cited.update(range(m.start(1), m.end(1)))
        for n in _NUMBER.findall(m.group(1)):
            if n not in PAPER_SECTIONS:
                out.append(f"{_where(path, text, m.start())}: Tachi 2011 has no section {n}")
    for m in _SEED.finditer(text):  # rule (d) reports it
        cited.update(range(m.start(), m.end()))
    for m in _BARE_SECTION.finditer(text):
        if m.start() in cited:
            continue
        if path.suffix == ".md":
            for n in _NUMBER.findall(m.group()):
                if n not in headings(path):
                    out.append(
                        f"{_where(path, text, m.start())}: section {n} is no heading of "
                        f"{path.relative_to(ROOT)}"
                    )
        else:
            out.append(
                f"{_where(path, text, m.start())}: '{m.group().strip()}' cites no source "
                "(write 'docs/geometry.md §N' or 'Tachi 2011 §N')"
            )
    return out


def seed_problems(path: Path, text: str) -> list[str]:
    """Rule (d)."""
    return [
        f"{_where(path, text, m.start())}: '{m.group()}' cites the paper by an undefined name; "
        "write 'Tachi 2011 §N' (or 'docs/geometry.md §N')"
        for m in _SEED.finditer(text)
    ]


def all_problems(files: list[Path]) -> list[str]:
    """Every problem of every file, each once (a line may mention a path twice)."""
    out = []
    for path in files:
        text = path.read_text(encoding="utf-8")
        out += path_problems(path, text) + section_problems(path, text) + seed_problems(path, text)
    return list(dict.fromkeys(out))


def test_citations_point_at_what_exists():
    problems = all_problems(scanned_files())
    assert not problems, "\n".join(problems)


def test_paper_sections_are_the_notes_reference_list():
    """Every section listed above is in the paper's entry of docs/geometry.md §11."""
    notes = (ROOT / "docs" / "geometry.md").read_text(encoding="utf-8")
    entry = notes[notes.index("## 11.") :].split("\n- ")[1]
    assert "One-DOF Rigid Foldable Structures from Space Curves" in entry
    for n in PAPER_SECTIONS:
        assert re.search(rf"(?<![\d.]){re.escape(n)}\s+[A-Za-z]", entry), n


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("see GEOMETRY.md section 2", ["GEOMETRY.md is not a file"]),
        ("see docs/geometry.md §99", ["has no section 99"]),
        ("see docs/geometry.md §3.2 and §3.9", ["has no section 3.9"]),
        ("(Tachi 2011 §4.4)", ["Tachi 2011 has no section 4.4"]),
        ("the zig-zag (seed 4.1)", ["'seed 4.1' cites the paper"]),
        ("a bare §3", ["cites no source"]),
        ("as in section 4", ["'section 4' cites no source"]),
        ("docs/geometry.md\n# §3.2 and Tachi 2011 §4.1", []),
        ("docs/thick_glued_panels.md §4, README.md", []),
    ],
)
def test_the_rules_catch_what_they_should(text, expected):
    fake = ROOT / "fabgen" / "_citation_probe.py"  # a path inside the repository, never written
    found = path_problems(fake, text) + section_problems(fake, text) + seed_problems(fake, text)
    for want in expected:
        assert any(want in f for f in found), (want, found)
    if not expected:
        assert found == []
    assert all(f.startswith("fabgen/_citation_probe.py:") for f in found)
