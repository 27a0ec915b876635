"""``fabrication.laser``: presets, per-operation overrides and DXF R12, read back by their readers.

Every preset x both DXF versions x every hinge method is made by ``fabgen make`` and read by
ezdxf (``recover`` and its audit) and LibreCAD (``dxf2pdf``, as in tests/test_dxf.py). The
expected layer names and colours are written out here, not taken from
``fabgen.export.laser_style``: they are the conventions the README promises.
"""

from __future__ import annotations

import hashlib
import json
import re
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import ezdxf
import numpy as np
import pytest
import yaml
from ezdxf import recover
from readers import assert_librecad_prints

from fabgen.cli import main
from fabgen.config import ConfigError, load_config
from fabgen.config.models import DXF_NAME_FORBIDDEN, R12_NAME
from fabgen.export.dxf import _fixed_metadata, dxf_document, dxf_text
from fabgen.export.laser_style import DEFAULT_STYLE, SHEET_OPERATIONS, laser_style
from fabgen.export.sheet_drawing import sheet_drawings
from fabgen.export.sheet_layout import laser_layout
from fabgen.pipeline import build

HINGES = ("membrane", "scored", "flexure", "none")
PRESETS = ("default", "lightburn", "shop")
VERSIONS = ("R2010", "R12")
NS = {"svg": "http://www.w3.org/2000/svg"}

#: operation -> (layer name, ACI, SVG stroke, DXF true colour or None), per preset.
EXPECTED = {
    # what fabgen wrote before fabrication.laser existed (export/dxf.py, LAYERS, LAYER_RGB)
    "default": {
        "CUT": ("CUT", 1, "#ff0000", None),
        "SCORE_VALLEY": ("SCORE_VALLEY", 5, "#0000ff", None),
        "SCORE_MOUNTAIN": ("SCORE_MOUNTAIN", 6, "#ff00ff", None),
        "PERFORATE": ("PERFORATE", 3, "#00c000", None),
        "ENGRAVE": ("ENGRAVE", 7, "#000000", None),
        "MEMBRANE": ("MEMBRANE", 4, "#00b0ff", None),
    },
    # LightBurn palette entries 02 red, 01 blue, 07 magenta, 03 green, 06 cyan, 05 orange
    "lightburn": {
        "CUT": ("C02_CUT", 1, "#ff0000", None),
        "SCORE_VALLEY": ("C01_SCORE_VALLEY", 5, "#0000ff", None),
        "SCORE_MOUNTAIN": ("C07_SCORE_MOUNTAIN", 6, "#ff00ff", None),
        "PERFORATE": ("C03_PERFORATE", 3, "#00e000", 0x00E000),
        "ENGRAVE": ("C06_ENGRAVE", 4, "#00e0e0", 0x00E0E0),
        "MEMBRANE": ("C05_MEMBRANE", 30, "#ff8000", 0xFF8000),
    },
    # red cuts through, blue scores, black engraves (true colour black: ACI 7 alone is
    # drawn white on a dark background)
    "shop": {
        "CUT": ("CUT", 1, "#ff0000", None),
        "SCORE_VALLEY": ("SCORE_VALLEY", 5, "#0000ff", None),
        "SCORE_MOUNTAIN": ("SCORE_MOUNTAIN", 5, "#0000ff", None),
        "PERFORATE": ("PERFORATE", 1, "#ff0000", None),
        "ENGRAVE": ("ENGRAVE", 7, "#000000", 0x000000),
        "MEMBRANE": ("MEMBRANE", 1, "#ff0000", None),
    },
}
#: mm, SVG stroke width per preset (None: the default preset's own widths per layer)
WIDTH = {"default": None, "lightburn": None, "shop": 0.0254}
DEFAULT_WIDTHS = {
    "CUT": 0.25,
    "SCORE_VALLEY": 0.2,
    "SCORE_MOUNTAIN": 0.2,
    "PERFORATE": 0.3,
    "ENGRAVE": 0.12,
    "MEMBRANE": 0.25,
}
#: LightBurn's colour palette 00..29, from its documentation
#: (https://docs.lightburnsoftware.com/2.0/Reference/UI/ColorPalette/, "RGB and Hex codes").
LIGHTBURN_PALETTE = [
    "000000", "0000FF", "FF0000", "00E000", "D0D000", "FF8000", "00E0E0", "FF00FF",
    "B4B4B4", "0000A0", "A00000", "00A000", "A0A000", "C08000", "00A0FF", "A000A0",
    "808080", "7D87B9", "BB7784", "4A6FE3", "D33F6A", "8CD78C", "F0B98D", "F6C4E1",
    "FA9ED4", "500A78", "B45A00", "004754", "86FA88", "FFDB66",
]  # fmt: skip


def _config(hinge: str, laser: dict | None) -> dict:
    fab: dict = {"hinge": hinge, "thickness": 0.5 if hinge == "scored" else 2.0}
    if laser is not None:
        fab["laser"] = laser
    return {
        "name": f"l-{hinge}",
        "curve": {"type": "helix", "radius": 60, "pitch": 40, "turns": 0.5, "samples": 12},
        "pattern": {"type": "strip", "fold_angle": 90, "width": 20},
        "motion": {"steps": 4},
        "fabrication": fab,
        "output": {"formats": ["json", "dxf"]},
    }


def _make(tmp: Path, config: dict) -> Path:
    tmp.mkdir(parents=True, exist_ok=True)
    path = tmp / "c.yaml"
    path.write_text(yaml.safe_dump(config), encoding="utf-8")
    out = tmp / "out"
    assert main(["make", str(path), "-o", str(out), "-q"]) == 0
    return out


_made: dict[tuple[str, str, str], Path] = {}


@pytest.fixture
def made(request, tmp_path_factory) -> tuple[str, str, str, Path]:
    """``(hinge, preset, version, output folder)``, each made once per module run."""
    key = request.param
    if key not in _made:
        hinge, preset, version = key
        tmp = tmp_path_factory.mktemp("-".join(key))
        _made[key] = _make(tmp, _config(hinge, {"preset": preset, "dxf_version": version}))
    return (*key, _made[key])


VARIANTS = [(h, p, v) for h in HINGES for p in PRESETS for v in VERSIONS]
variants = pytest.mark.parametrize(
    "made", VARIANTS, ids=["-".join(k) for k in VARIANTS], indirect=True
)


def _dxfs(out: Path) -> list[Path]:
    return sorted(out.glob("*.dxf"))


def _entities(path: Path) -> list[tuple[str, str, int, int | None, bool, np.ndarray]]:
    """``(type, layer, ACI, true colour, closed, points (k, 2))`` of every entity."""
    out = []
    for e in ezdxf.readfile(path).modelspace():
        kind = e.dxftype()
        if kind == "LINE":
            pts, closed = [e.dxf.start, e.dxf.end], False
        elif kind == "LWPOLYLINE":
            pts, closed = list(e.get_points("xy")), bool(e.closed)
        else:
            assert kind == "POLYLINE", kind
            pts, closed = [v.dxf.location for v in e.vertices], e.is_closed
        tc = e.dxf.get("true_color")
        xy = np.array([(p[0], p[1]) for p in pts])
        out.append((kind, e.dxf.layer, e.dxf.get("color", 256), tc, closed, xy))
    return out


@variants
def test_ezdxf_recovers_every_variant_without_errors(made):
    hinge, preset, version, out = made
    paths = _dxfs(out)
    assert len(paths) == (2 if hinge == "membrane" else 1)
    for path in paths:
        doc, auditor = recover.readfile(path)
        assert not auditor.has_errors, [str(e.message) for e in auditor.errors]
        assert doc.dxfversion == {"R2010": "AC1024", "R12": "AC1009"}[version]
        if version == "R2010":  # R12 has neither header variable: its numbers are mm
            assert doc.header["$INSUNITS"] == 4 and doc.header["$MEASUREMENT"] == 1
        kinds = {e.dxftype() for e in doc.modelspace()}
        assert kinds <= ({"LINE", "POLYLINE"} if version == "R12" else {"LINE", "LWPOLYLINE"})
        assert kinds  # something on every sheet
        text = path.read_text(encoding="utf-8")
        if version == "R12":
            assert "LWPOLYLINE" not in text and "\n420\n" not in text  # ACI only
            ours = [t.dxf.name for t in doc.layers if t.dxf.name not in ("0", "Defpoints")]
            assert ours and all(R12_NAME.fullmatch(n) for n in ours), ours  # ezdxf's own two


@variants
def test_every_operation_has_the_layer_and_colour_of_its_preset(made):
    hinge, preset, version, out = made
    by_name = {name: (op, aci, tc) for op, (name, aci, _, tc) in EXPECTED[preset].items()}
    for path in _dxfs(out):
        doc = ezdxf.readfile(path)
        seen = set()
        for _, layer, aci, tc, _, _ in _entities(path):
            assert layer in by_name, (path.name, layer)
            op, want_aci, want_tc = by_name[layer]
            assert aci == want_aci, (layer, aci)
            assert tc == (None if version == "R12" else want_tc), (layer, tc)
            table = doc.layers.get(layer)
            assert table.dxf.color == want_aci
            seen.add(op)
        # which operations a sheet of each method carries
        if "_membrane_" in path.name:
            assert seen == {"MEMBRANE", "ENGRAVE"}
        elif hinge in ("scored", "flexure"):  # pieces cut whole, creases scored
            assert seen == {"CUT", "SCORE_VALLEY", "PERFORATE", "ENGRAVE"}
        else:
            assert seen == {"CUT", "ENGRAVE"}
        assert seen <= set(SHEET_OPERATIONS[hinge])  # what the warnings are about


@variants
def test_svg_sheets_carry_the_same_colours(made):
    hinge, preset, version, out = made
    svgs = sorted(out.glob("*_[0-9][0-9].svg"))
    assert [p.stem for p in svgs] == [p.stem for p in _dxfs(out)]
    for path in svgs:
        root = ET.parse(path).getroot()
        groups = [g for g in root.findall("svg:g", NS) if g.get("id") != "sheet-edge"]
        assert groups
        for g in groups:
            name, _, rgb, _ = EXPECTED[preset][g.get("id")]
            assert g.get("stroke") == rgb
            width = WIDTH[preset] or DEFAULT_WIDTHS[g.get("id")]
            assert float(g.get("stroke-width")) == pytest.approx(width)
            title = g.find("svg:title", NS)
            assert (title.text if title is not None else g.get("id")) == name


def _geometry(out: Path) -> dict[str, list]:
    """Per file, the sorted entities by kind of line (open/closed) and coordinates only."""
    return {
        p.name: sorted(
            (closed, len(xy), tuple(np.round(xy, 9).ravel()))
            for _, _, _, _, closed, xy in _entities(p)
        )
        for p in _dxfs(out)
    }


@pytest.mark.parametrize("hinge", HINGES)
def test_the_geometry_is_the_same_in_every_variant(hinge, tmp_path_factory):
    keys = [(hinge, p, v) for p in PRESETS for v in VERSIONS]
    for key in keys:
        if key not in _made:
            _made[key] = _make(
                tmp_path_factory.mktemp("-".join(key)),
                _config(hinge, {"preset": key[1], "dxf_version": key[2]}),
            )
    first = _geometry(_made[keys[0]])
    assert sum(len(v) for v in first.values()) > 10
    for key in keys[1:]:
        assert _geometry(_made[key]) == first, key


def test_no_laser_key_writes_what_preset_default_writes(tmp_path: Path):
    """A config without ``laser`` and one with the default spelled out give the same bytes,
    on the default colours (checked above against the table fabgen always wrote; the bytes
    were also compared with files of main before fabrication.laser, by hand)."""
    for hinge in ("membrane", "scored"):
        a = _make(tmp_path / f"a-{hinge}", _config(hinge, None))
        b = _make(
            tmp_path / f"b-{hinge}", _config(hinge, {"preset": "default", "dxf_version": "R2010"})
        )
        names = sorted(p.name for p in a.glob("*_[0-9][0-9].*"))
        assert names == sorted(p.name for p in b.glob("*_[0-9][0-9].*")) and names
        for n in names:
            assert (a / n).read_bytes() == (b / n).read_bytes(), n


@pytest.mark.parametrize("preset", PRESETS)
def test_the_fast_writer_writes_what_ezdxf_writes(preset: str, tmp_path: Path):
    """``dxf_text`` formats R2010 entities itself: the same bytes as ezdxf's own document,
    true colours included, also on the scored sheet with mountains scored (SCORE_MOUNTAIN)."""
    plan = build(load_config(_write(tmp_path, _config("scored", None))))
    layout = laser_layout(plan.cp, (600.0, 400.0), 0.15, "scored", True)
    (sheet,), _ = sheet_drawings(plan.cp, layout, "x", "scored", mountain="score")
    style, _ = laser_style(preset)
    drawing = replace(sheet, style=style)
    assert "SCORE_MOUNTAIN" in drawing.layers
    path = tmp_path / "ezdxf.dxf"
    with _fixed_metadata():
        dxf_document(drawing).saveas(path)
    assert dxf_text(drawing) == path.read_text(encoding="utf-8")
    for _, layer, aci, tc, _, _ in _entities(path):
        op = next(k for k, v in EXPECTED[preset].items() if v[0] == layer)
        assert (aci, tc) == (EXPECTED[preset][op][1], EXPECTED[preset][op][3]), layer


def _write(tmp: Path, config: dict) -> Path:
    path = tmp / "c.yaml"
    path.write_text(yaml.safe_dump(config), encoding="utf-8")
    return path


def test_lightburn_layers_are_distinct_palette_entries():
    """Each operation's colour is its LightBurn palette entry exactly (R2010: true colour),
    and the nearest palette entry to its ACI colour (R12) is that entry too, so a program that
    maps a colour to the nearest entry of its palette puts it on the named layer. LightBurn
    itself is proprietary and not run here."""
    from ezdxf.colors import aci2rgb

    palette = np.array([[int(h[i : i + 2], 16) for i in (0, 2, 4)] for h in LIGHTBURN_PALETTE])
    entries = []
    for op, (name, aci, rgb, _) in EXPECTED["lightburn"].items():
        number = int(re.fullmatch(r"C(\d\d)_" + op, name)[1])
        assert rgb.lstrip("#").upper() == LIGHTBURN_PALETTE[number], op
        nearest = np.argmin(((palette - np.array(aci2rgb(aci))) ** 2).sum(axis=1))
        assert nearest == number, (op, aci, nearest)
        entries.append(number)
    assert len(set(entries)) == len(entries)


def test_r12_warns_of_colours_no_aci_has(tmp_path: Path):
    lb = _make(tmp_path / "lb", _config("scored", {"preset": "lightburn", "dxf_version": "R12"}))
    warnings = json.loads((lb / "report.json").read_text(encoding="utf-8"))["warnings"]
    said = [w for w in warnings if "R12 has no true colour" in w]
    # the operations of a scored sheet whose colours no ACI has (not MEMBRANE: not on it)
    assert sorted(re.search(r"colour: (\w+)", w)[1] for w in said) == ["ENGRAVE", "PERFORATE"]
    assert any("#00e000" in w and "ACI, 3" in w for w in said)
    for preset in ("shop", "default"):  # exact ACI colours (shop's black is ACI 7)
        out = _make(tmp_path / preset, _config("scored", {"preset": preset, "dxf_version": "R12"}))
        report = json.loads((out / "report.json").read_text(encoding="utf-8"))
        assert not [w for w in report["warnings"] if "R12" in w]


def test_overrides_set_name_and_colour(tmp_path: Path):
    laser = {
        "preset": "shop",
        "layers": {"CUT": {"name": "Laser Cut", "color": "#12AB34"}, "ENGRAVE": {"name": "Mark"}},
    }
    out = _make(tmp_path, _config("membrane", laser))
    sheet = next(p for p in _dxfs(out) if "_sheet_" in p.name)
    got = {(layer, aci, tc) for _, layer, aci, tc, _, _ in _entities(sheet)}
    assert got == {("Laser Cut", 102, 0x12AB34), ("Mark", 7, 0x000000)}  # 102: nearest ACI
    svg = ET.parse(sheet.with_suffix(".svg")).getroot()
    cut = next(g for g in svg.findall("svg:g", NS) if g.get("id") == "CUT")
    assert cut.get("stroke") == "#12ab34" and cut.find("svg:title", NS).text == "Laser Cut"


BAD = [
    ({"layers": {"CUT": {"color": "red"}}}, "fabrication.laser.layers.CUT.color", "#rrggbb"),
    ({"layers": {"CUT": {"color": "#12345"}}}, "fabrication.laser.layers.CUT.color", "#rrggbb"),
    ({"layers": {"ENGRAVE": {"name": "a|b"}}}, "fabrication.laser.layers.ENGRAVE.name", "|"),
    ({"layers": {"CUT": {"name": "x" * 256}}}, "fabrication.laser.layers.CUT.name", "255"),
    ({"layers": {"CUT": {"name": " "}}}, "fabrication.laser.layers.CUT.name", "DXF layer"),
    (
        {"dxf_version": "R12", "layers": {"CUT": {"name": "Cut"}}},
        "fabrication.laser.layers.CUT.name",
        "e.g. CUT",
    ),
    (
        {"dxf_version": "R12", "layers": {"CUT": {"name": "A" * 32}}},
        "fabrication.laser.layers.CUT.name",
        "31",
    ),
    (
        {"preset": "lightburn", "layers": {"ENGRAVE": {"name": "c02_cut"}}},
        "fabrication.laser.layers.ENGRAVE.name",
        "layer of CUT",
    ),
    ({"layers": {"CUTT": {}}}, "fabrication.laser.layers.CUTT", "did you mean 'CUT'"),
    ({"preset": "lightbrun"}, "fabrication.laser.preset", "lightburn"),
    ({"dxf_version": "R14"}, "fabrication.laser.dxf_version", "R12"),
]


@pytest.mark.parametrize("laser, key, hint", BAD, ids=[str(b[0]) for b in BAD])
def test_bad_laser_settings_are_refused_with_their_key(tmp_path, capsys, laser, key, hint):
    path = _write(tmp_path, _config("membrane", laser))
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert key in str(err.value) and hint in str(err.value), str(err.value)
    assert main(["make", str(path), "-o", str(tmp_path / "out"), "-q"]) == 2
    assert key in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_name_rules_agree_with_ezdxf():
    """Every character ezdxf refuses in a layer name is refused here (ezdxf/lldxf/const.py
    INVALID_NAME_CHARACTERS); the R12 rule is ezdxf's r12strict.R12NameTranslator's."""
    from ezdxf.lldxf.const import INVALID_NAME_CHARACTERS
    from ezdxf.r12strict import R12NameTranslator

    assert set(INVALID_NAME_CHARACTERS) <= set(DXF_NAME_FORBIDDEN)
    for c in map(chr, range(32, 127)):
        assert bool(R12_NAME.fullmatch(c)) == (c in R12NameTranslator.VALID_R12_NAME_CHARS)
    assert R12_NAME.fullmatch("A" * 31) and not R12_NAME.fullmatch("A" * 32)
    for preset in PRESETS:  # every preset is an R12 preset too
        assert all(R12_NAME.fullmatch(n) for n, *_ in EXPECTED[preset].values())


def test_default_style_is_what_fabgen_wrote_before():
    for op, (name, aci, rgb, _) in EXPECTED["default"].items():
        s = DEFAULT_STYLE[op]
        assert (s.name, s.aci, s.rgb, s.width, s.true_color) == (
            name,
            aci,
            rgb,
            DEFAULT_WIDTHS[op],
            False,
        )


@variants
def test_librecad_reads_every_variant(made, tmp_path: Path):
    *_, out = made
    assert_librecad_prints(_dxfs(out), tmp_path)


def test_an_override_colour_in_r12_is_the_nearest_aci_and_warned(tmp_path: Path):
    laser = {"dxf_version": "R12", "layers": {"CUT": {"name": "MY-CUT", "color": "#12ab34"}}}
    out = _make(tmp_path, _config("none", laser))
    (sheet,) = _dxfs(out)
    assert {(layer, aci, tc) for _, layer, aci, tc, _, _ in _entities(sheet)} == {
        ("MY-CUT", 102, None),  # ezdxf's table: ACI 102 is the nearest
        ("ENGRAVE", 7, None),
    }
    warnings = json.loads((out / "report.json").read_text(encoding="utf-8"))["warnings"]
    assert [w for w in warnings if "R12" in w] == [
        "fabrication.laser: DXF R12 has no true colour: CUT #12ab34 is written as the "
        "nearest ACI, 102 (#00a529)"
    ]


#: sha256 (first 16 hex digits) of the laser files of ``_config(hinge, None)``, made by main
#: at 3989db9, before fabrication.laser existed. A change of the geometry (not of the
#: colours) changes them too: then make them again with the code of that change, after
#: checking the default layers and colours are still those of EXPECTED["default"]. The DXF
#: files' made again after the development's least-squares fit (coordinates within 1.7e-13 mm).
BEFORE = {
    "l-membrane_membrane_01.dxf": "41045d448c717383",
    "l-membrane_membrane_01.svg": "0e98be073921fad4",
    "l-membrane_sheet_01.dxf": "c791a1424a3b724b",
    "l-membrane_sheet_01.svg": "0999b0b042a2b50b",
    "l-scored_sheet_01.dxf": "ba03e376594e44f2",
    "l-scored_sheet_01.svg": "a04779e378f9fcd2",
    "l-flexure_sheet_01.dxf": "ba03e376594e44f2",
    "l-flexure_sheet_01.svg": "6e2842020f2bd89a",
    "l-none_sheet_01.dxf": "08e7facb7fd2464f",
    "l-none_sheet_01.svg": "9d1598c1fa0ad2b0",
}


@pytest.mark.parametrize("hinge", HINGES)
def test_without_laser_the_files_are_those_of_before(hinge: str, tmp_path: Path):
    out = _make(tmp_path, _config(hinge, None))
    got = {
        p.name: hashlib.sha256(p.read_bytes()).hexdigest()[:16]
        for p in sorted(out.glob("*_[0-9][0-9].*"))
    }
    assert got == {k: v for k, v in BEFORE.items() if k.startswith(f"l-{hinge}_")}
