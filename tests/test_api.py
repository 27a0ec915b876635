"""The public Python API: configs from files and data, designs in memory, one error type."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import fabgen
from fabgen.config import ConfigError, key_path

ROOT = Path(__file__).resolve().parents[1]
HELIX = ROOT / "configs" / "helix_strip.yaml"


def helix_data(**pattern) -> dict:
    """A helix strip config made up here, as a mapping."""
    return {
        "name": "api_helix",
        "curve": {"type": "helix", "radius": 55.0, "pitch": 35.0, "turns": 0.8, "samples": 30},
        "pattern": {"type": "strip", "fold_angle": 80.0, "width": 16.0, **pattern},
        "motion": {"steps": 9},
    }


def test_import_fabgen_loads_no_cad_kernel():
    code = (
        "import sys, fabgen; fabgen.load_config; fabgen.FabgenError; print(sorted(m for m in "
        "sys.modules if m.split('.')[0] in ('build123d', 'OCP', 'manifold3d')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_every_public_name_resolves():
    for name in fabgen.__all__:
        assert getattr(fabgen, name) is not None, name
    with pytest.raises(AttributeError):
        fabgen.no_such_name  # noqa: B018


def test_one_exception_base():
    for cls in (fabgen.ConfigError, fabgen.GeometryError, fabgen.KinematicsError):
        assert issubclass(cls, fabgen.FabgenError)


def test_config_from_dict_matches_the_file():
    """The same data as a file and as a mapping give the same validated model."""
    data = yaml.safe_load(HELIX.read_text())
    from_dict = fabgen.config_from_dict(data)
    from_file = fabgen.load_config(HELIX)
    assert from_dict.config == from_file.config
    assert fabgen.config_hash(from_dict) == fabgen.config_hash(from_file)


def test_config_from_dict_errors_name_key_paths():
    data = helix_data()
    data["curve"]["radius"] = -3
    data["pattern"]["widht"] = 4
    with pytest.raises(fabgen.FabgenError) as caught:
        fabgen.config_from_dict(data, source="mine")
    err = caught.value
    assert isinstance(err, ConfigError)
    keys = {i.key for i in err.issues}
    assert {"curve.radius", "pattern.widht"} <= keys, keys
    assert err.key == err.issues[0].key and err.message == err.issues[0].message
    assert str(err).startswith("mine: ")
    assert "did you mean 'width'" in str(err)


def test_config_errors_from_a_file_carry_file_and_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(helix_data(fold_angle=190.0), sort_keys=False))
    with pytest.raises(fabgen.FabgenError) as caught:
        fabgen.load_config(path)
    text = path.read_text().splitlines()
    line = next(i for i, t in enumerate(text, 1) if "fold_angle" in t)
    assert caught.value.key == "pattern.fold_angle"
    assert caught.value.location == f"{path}:{line}"


@pytest.mark.parametrize(
    ("dotted", "path"),
    [
        ("pattern.fold_angle", ("pattern", "fold_angle")),
        ("pattern.strips_left[2]", ("pattern", "strips_left", 2)),
        ("a[0][1].b", ("a", 0, 1, "b")),
    ],
)
def test_key_path(dotted, path):
    assert key_path(dotted) == path


@pytest.mark.parametrize("bad", ["", "a..b", "a.[1]", "pattern.1x", "a[b]"])
def test_key_path_refuses(bad):
    with pytest.raises(ValueError, match="dotted config key"):
        key_path(bad)


def test_with_values_sets_and_validates():
    base = fabgen.config_from_dict(helix_data())
    changed = fabgen.with_values(
        base, {"pattern.fold_angle": np.float64(65.5), "fabrication.thickness": 1.25}
    )
    assert changed.config.pattern.fold_angle == 65.5
    assert changed.config.fabrication.thickness == 1.25
    assert base.config.pattern.fold_angle == 80.0, "the base config is left as it was"
    assert fabgen.config_hash(changed) != fabgen.config_hash(base)
    assert fabgen.config_hash(fabgen.with_values(base, {})) == fabgen.config_hash(base)
    with pytest.raises(ConfigError) as caught:
        fabgen.with_values(base, {"pattern.fold_angle": 200})
    assert caught.value.key == "pattern.fold_angle"
    with pytest.raises(ConfigError, match=r"no item \[5\]"):
        fabgen.with_values(base, {"curve.radius[5]": 1})


def test_geometry_refusal_is_located_in_the_file(tmp_path):
    """A design the geometry refuses, built from a file, names the key's line."""
    data = helix_data(width=200.0)  # panels so wide that their rulings cross
    path = tmp_path / "wide.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(fabgen.GeometryError) as caught:
        fabgen.build(path)
    err = caught.value
    assert isinstance(err, fabgen.FabgenError) and err.key and err.message
    line = fabgen.load_config(path).line_of(err.key)
    assert err.location == f"{path}:{line}"
    with pytest.raises(fabgen.GeometryError) as from_data:
        fabgen.build(data)
    assert from_data.value.key == err.key and from_data.value.location is None


def test_design_summary_agrees_with_make(tmp_path):
    """Every summary figure equals what make writes into report.json for the same config."""
    rng = np.random.default_rng(16)
    data = helix_data(fold_angle=float(rng.uniform(60, 110)), width=float(rng.uniform(12, 18)))
    design = fabgen.build(data)
    summary = design.summary()
    assert tuple(summary) == fabgen.SUMMARY_FIGURES
    report = fabgen.make(data, tmp_path / "out").report
    free = report["collision_free_range_deg"]
    assert summary["panels"] == report["panels"] == design.crease_pattern.n_faces
    assert summary["dof"] == report["dof"] == 1
    assert summary["checks_passed"] is report["checks_passed"] is True
    assert summary["buildable"] is report["buildable"]
    assert (summary["free_from_deg"], summary["free_to_deg"]) == tuple(free)
    assert summary["folded_volume_cm3"] == report["folded_volume_cm3"]
    assert summary["folded_extent_mm"] == max(report["folded_extent_mm"])
    assert summary["sheets"] == len(list((tmp_path / "out").glob("*_sheet_*.dxf")))
    ratio = summary["deployed_volume_cm3"] / summary["folded_volume_cm3"]
    assert summary["packing_ratio"] == pytest.approx(ratio, rel=1e-15)
    json.dumps(summary)  # JSON-ready


def test_deployed_volume_is_the_designed_states_box():
    """The deployed box is that of the thick panels in the designed state: it holds the
    designed crease pattern's vertices, and the boards add at most their thickness on each
    side."""
    for thickness in (0.5, 2.5):
        design = fabgen.build({**helix_data(), "fabrication": {"thickness": thickness}})
        span = np.ptp(design.crease_pattern.vertices_3d, axis=0)
        deployed = design.fabricate().deployed_extent_mm
        assert np.all(deployed >= span - 1e-9 * span.max())
        assert np.all(deployed <= span + 2 * thickness + 1e-9 * span.max())


def test_design_write_reuses_the_sweep_and_matches_make(tmp_path):
    """Design.write gives the same files as make, byte for byte (but report timings)."""
    data = helix_data()
    design = fabgen.build(data)
    design.summary()
    swept = design.fabricate()
    written = design.write(tmp_path / "a", formats=["fold", "svg", "dxf", "json"])
    assert design.fabricate() is swept, "the sweep is kept, not redone"
    made = fabgen.make(data, tmp_path / "b", formats=["fold", "svg", "dxf", "json"])
    names = sorted(p.name for p in written.files)
    assert names == sorted(p.name for p in made.files) and "api_helix.fold" in names
    for name in names:
        a, b = (tmp_path / d / name for d in ("a", "b"))
        if name == "report.json":
            ja, jb = (json.loads(p.read_text()) for p in (a, b))
            ja.pop("timings_s"), jb.pop("timings_s")
            assert ja == jb
        else:
            assert a.read_bytes() == b.read_bytes(), name


def test_write_failure_keeps_earlier_results(tmp_path):
    out = tmp_path / "out"
    fabgen.make(helix_data(), out, formats=["fold"])
    before = (out / "api_helix.fold").read_bytes()
    design = fabgen.build(helix_data(fold_angle=50.0))
    (tmp_path / "blocker").write_text("a file where a folder should go")
    with pytest.raises(OSError):
        design.write(tmp_path / "blocker" / "x", formats=["fold"])
    assert (out / "api_helix.fold").read_bytes() == before


#: The pages whose Python examples run as written: the README's short one, docs/use.md's loop.
PYTHON_EXAMPLES = ["README.md", "docs/use.md"]


def python_example(page: str) -> str:
    """The first ``python`` code block of a page."""
    text = (ROOT / page).read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, f"{page} has a Python example"
    return blocks[0]


@pytest.mark.parametrize("page", PYTHON_EXAMPLES)
def test_python_examples_run(page, tmp_path, monkeypatch):
    """The Python examples of the README and docs/use.md run as written, from the project
    folder."""
    monkeypatch.chdir(ROOT)
    code = python_example(page).replace('"output/', f'"{tmp_path}/')
    namespace: dict = {}
    exec(compile(code, page, "exec"), namespace)  # noqa: S102
    assert list(tmp_path.iterdir()), "the example writes files"
