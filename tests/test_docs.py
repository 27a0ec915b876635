"""The README and the docs pages: their pictures are what the examples build today, the
config reference is generated from the models, the README stays short and every relative
link points at a file."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from examples import EXAMPLE_CONFIGS

from fabgen.cli import main

ROOT = Path(__file__).parents[1]
SVGS = sorted(re.findall(r"docs/images/(\w+)_cp\.svg", (ROOT / "README.md").read_text()))


def test_readme_shows_every_example():
    examples = {p.stem for p in EXAMPLE_CONFIGS} - {"csv_strip", "polyline_strip"}
    assert examples <= set(SVGS)
    for name in SVGS:
        assert (ROOT / "docs" / "images" / f"{name}_cp.svg").is_file()
        assert (ROOT / "docs" / "images" / f"{name}_motion.png").is_file()


@pytest.mark.parametrize("name", SVGS)
def test_gallery_crease_patterns_are_current(name, tmp_path):
    assert (
        main(
            [
                "make",
                str(ROOT / "configs" / f"{name}.yaml"),
                "-o",
                str(tmp_path),
                "-q",
                "--formats",
                "svg",
            ]
        )
        == 0
    )
    built = (tmp_path / f"{name}_cp.svg").read_bytes()
    assert built == (ROOT / "docs" / "images" / f"{name}_cp.svg").read_bytes(), (
        f"docs/images/{name}_cp.svg is stale: rebuild it with fabgen make --formats svg,png"
    )


PROBLEMS = sorted(re.findall(r"docs/images/(\w+)_problem\.svg", (ROOT / "README.md").read_text()))


def test_readme_shows_a_problem_picture():
    assert PROBLEMS, "the README's designer's loop shows a _problem.svg"


@pytest.mark.parametrize("name", PROBLEMS)
def test_problem_pictures_are_what_check_writes(name, tmp_path, capsys):
    """The README's refused example is refused by ``check``, which writes that picture."""
    config = ROOT / "docs" / "examples" / f"{name}.yaml"
    assert main(["check", str(config), "-o", str(tmp_path)]) == 2
    assert "picture of the problem" in capsys.readouterr().err
    built = (tmp_path / f"{name}_problem.svg").read_bytes()
    assert built == (ROOT / "docs" / "images" / f"{name}_problem.svg").read_bytes(), (
        f"docs/images/{name}_problem.svg is stale: rebuild it with fabgen check -o"
    )


def test_config_reference_is_generated_from_the_models():
    from fabgen.config.reference import config_reference

    text = (ROOT / "docs" / "config.md").read_text(encoding="utf-8")
    start, end = "<!-- config-reference:start -->\n", "<!-- config-reference:end -->"
    assert text.split(start, 1)[1].split(end, 1)[0] == config_reference(), (
        "the config reference in docs/config.md is stale: regenerate it from "
        "fabgen.config.reference"
    )
    for key in ("strips_left", "cells", "hinge_gap", "max_fold_angle", "formats", "amplitude"):
        assert f"| `{key}` |" in config_reference()


#: The README's budget: a newcomer reads it in ten minutes; the rest is in docs/.
README_MAX_WORDS = 1500
README_MAX_SENTENCE_WORDS = 50

#: The pages whose relative links must point at files: the README, CONTRIBUTING.md and every
#: page in docs/.
LINKED_PAGES = [
    "README.md",
    "CONTRIBUTING.md",
    *sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("*.md")),
]


def prose(markdown: str) -> str:
    """The text a reader reads: fenced code blocks and HTML comments dropped, and each link or
    image reduced to its text (``[text](target)`` -> ``[text]``)."""
    text = re.sub(r"<!--.*?-->", " ", markdown, flags=re.S)
    text = re.sub(r"^(```|~~~).*?^\1[^\n]*$", " ", text, flags=re.S | re.M)
    return re.sub(r"(!?\[[^\]]*\])\([^)]*\)", r"\1", text)


def counted(tokens: list[str]) -> list[str]:
    """The tokens that are words: those with a letter or a digit."""
    return [t for t in tokens if re.search(r"[^\W_]", t)]


def sentences(markdown: str) -> list[list[str]]:
    """The words of each sentence of :func:`prose`: split at blank lines, headings, table
    cells (``|``), list items and at ``.``, ``!`` or ``?`` followed by white space or the
    end."""
    found = []
    for block in re.split(r"\n\s*\n|^#+ .*$", prose(markdown), flags=re.M):
        for cell in block.split("|"):
            for item in re.split(r"^\s*(?:[-*+]|\d+\.)\s+", cell, flags=re.M):
                for sentence in re.split(r"(?<=[.!?])(?:\s+|$)", item):
                    words = counted(sentence.split())
                    if words:
                        found.append(words)
    return found


def test_readme_reads_in_ten_minutes():
    """At most 1,500 words and no sentence over 50 words.

    A word is a white-space token with a letter or a digit, counted in the text and the tables
    but not in fenced code blocks, HTML comments or link and image targets. Sentences end at
    ``.``, ``!`` or ``?`` followed by white space or the end, and at blank lines, headings,
    table cells and list items.
    """
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    words = len(counted(prose(text).split()))
    assert words <= README_MAX_WORDS, (
        f"README.md has {words} words, over {README_MAX_WORDS}: move details to docs/"
    )
    long = [s for s in sentences(text) if len(s) > README_MAX_SENTENCE_WORDS]
    assert not long, "README.md sentences over 50 words:\n" + "\n".join(
        f"{len(s)} words: {' '.join(s[:12])} ..." for s in long
    )


def test_readme_first_sh_block_is_the_install_and_the_test_command():
    """``.ci/run`` runs the second line of the README's first ``sh`` block."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = text.split("```sh\n", 1)[1].split("```", 1)[0].splitlines()
    assert block[0].startswith("python3 -m venv .venv && .venv/bin/pip install -e . && ")
    assert block[1].startswith("python3 -m venv .venv && .venv/bin/pip install -e '.[test]'")
    assert block[1].endswith(".venv/bin/python -m pytest")


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """The anchors of a markdown page's headings (outside code blocks)."""
    text = re.sub(r"^```.*?^```[^\n]*$", " ", page.read_text(encoding="utf-8"), flags=re.S | re.M)
    return {slug(h) for h in re.findall(r"^#+ (.*)$", text, flags=re.M)}


def links(markdown: str) -> list[str]:
    """The targets of the inline links and images, outside code blocks and code spans."""
    text = re.sub(r"^```.*?^```[^\n]*$", " ", markdown, flags=re.S | re.M)
    text = re.sub(r"`[^`\n]*`", " ", text)
    return re.findall(r"!?\[[^\]]*\]\(([^)\s]+)\)", text)


@pytest.mark.parametrize("name", LINKED_PAGES)
def test_relative_links_point_at_files(name):
    page = ROOT / name
    assert page.is_file(), f"{name} is missing"
    broken = []
    for target in links(page.read_text(encoding="utf-8")):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        linked = (page.parent / path).resolve() if path else page
        relative = linked.relative_to(ROOT).as_posix() if linked.is_relative_to(ROOT) else None
        if not linked.exists():
            broken.append(f"{target}: no such file")
        elif anchor and linked.suffix == ".md" and anchor not in anchors(linked):
            broken.append(f"{target}: no heading #{anchor} in {relative}")
    assert not broken, f"{name}: " + "; ".join(broken)
