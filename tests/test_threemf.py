"""3MF files through the CLI, read back by lib3mf and trimesh, the plate sliced by PrusaSlicer.

``<name>.3mf`` is the print plate (one object per panel, or per printed body with
``hinge: flexure``), ``<name>_folded.3mf`` the designed state (one object per panel). lib3mf
(the 3MF consortium's reference library, what build123d reads 3MF with) reads the objects,
their names, base-material colours and unit; the volumes are compared with those of the
panels' hexahedra; trimesh checks each object is watertight; PrusaSlicer reads the plate
(``--info``: every object manifold) and slices it to G-code.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import zipfile
from dataclasses import dataclass
from pathlib import Path

import lib3mf
import numpy as np
import pytest
import trimesh
import yaml

from fabgen.cli import main
from fabgen.config import load_config
from fabgen.fabrication.panels import HEX_TRIANGLES, face_transforms, place_panels
from fabgen.palette import PALETTE
from fabgen.pipeline import build, fabrication_plan

ROOT = Path(__file__).resolve().parents[1]

#: (config, hinge): two sheets of the cylinder (two colours) and the printed flexure bodies.
CASES = [("helix_cylinder", "membrane"), ("helix_strip", "flexure"), ("helix_strip", "none")]


@dataclass(frozen=True)
class Built:
    name: str
    hinge: str
    out: Path
    flat: np.ndarray  # (f, 8, 3) the panels as made, crease pattern
    designed: np.ndarray  # (f, 8, 3)
    face_sheet: np.ndarray  # (f,)


def _volumes(vertices: np.ndarray) -> np.ndarray:
    """Hexahedron volumes (divergence theorem over ``HEX_TRIANGLES``), mm^3."""
    p = vertices[:, HEX_TRIANGLES]
    return np.einsum("nti,nti->n", p[:, :, 0], np.cross(p[:, :, 1], p[:, :, 2])) / 6.0


@pytest.fixture(scope="module", params=CASES, ids=[f"{c}-{h}" for c, h in CASES])
def built(request, tmp_path_factory) -> Built:
    config, hinge = request.param
    tmp = tmp_path_factory.mktemp(f"{config}-{hinge}")
    doc = yaml.safe_load((ROOT / "configs" / f"{config}.yaml").read_text())
    doc.setdefault("fabrication", {})["hinge"] = hinge
    doc.pop("output", None)
    cfg = tmp / f"{config}.yaml"
    cfg.write_text(yaml.safe_dump(doc))
    out = tmp / "out"
    assert main(["make", str(cfg), "-o", str(out), "-q", "--formats", "3mf"]) == 0
    loaded = load_config(cfg)
    plan = build(loaded, None, ["3mf"])
    made = fabrication_plan(plan, {"3mf"})
    cp = plan.cp
    rot, t = face_transforms(cp.vertices_2d, cp.faces, cp.vertices_3d[None])
    designed = place_panels(made.panels, rot, t)[0]
    return Built(loaded.name, hinge, out, made.panels.vertices, designed, cp.face_sheet)


def _read(path: Path) -> tuple[lib3mf.Model, list[dict]]:
    """The model and its mesh objects (name, vertices, triangles, sRGB colour 0..255)."""
    model = lib3mf.get_wrapper().CreateModel()
    reader = model.QueryReader("3mf")
    reader.ReadFromFile(str(path))
    assert reader.GetWarningCount() == 0
    objects = []
    it = model.GetMeshObjects()
    while it.MoveNext():
        obj = it.GetCurrentMeshObject()
        res, prop, has = obj.GetObjectLevelProperty()
        assert has
        color = model.GetBaseMaterialGroupByID(res).GetDisplayColor(prop)
        objects.append(
            {
                "name": obj.GetName(),
                "vertices": np.array([v.Coordinates[:] for v in obj.GetVertices()]),
                "triangles": np.array([t.Indices[:] for t in obj.GetTriangleIndices()]),
                "rgb": (color.Red, color.Green, color.Blue),
                "closed": obj.IsManifoldAndOriented(),
            }
        )
    assert model.GetBuildItems().Count() == len(objects)
    return model, objects


def _mesh_volume(o: dict) -> float:
    p = o["vertices"][o["triangles"]]
    return float(np.einsum("ti,ti->t", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


def _rgb(sheet: np.ndarray) -> list[tuple[int, int, int]]:
    """The palette colour of each sheet as 8-bit sRGB (how 3MF writes a colour)."""
    c = np.round(PALETTE[np.asarray(sheet) % len(PALETTE)] * 255).astype(int)
    return [tuple(x) for x in c.tolist()]


def test_folded_file_is_one_named_coloured_object_per_panel(built: Built) -> None:
    model, objects = _read(built.out / f"{built.name}_folded.3mf")
    assert model.GetUnit() == lib3mf.ModelUnit.MilliMeter
    f = len(built.designed)
    assert [o["name"] for o in objects] == [f"panel_{i}" for i in range(f)]
    assert [o["rgb"] for o in objects] == _rgb(built.face_sheet)
    got = np.array([_mesh_volume(o) for o in objects])
    np.testing.assert_allclose(got, _volumes(built.designed), rtol=1e-4)
    for o, corners in zip(objects, built.designed, strict=True):  # where the design has it
        assert o["closed"], o["name"]
        d = np.linalg.norm(o["vertices"][:, None] - corners[None], axis=2)
        assert d.min(axis=1).max() < 1e-5 and d.min(axis=0).max() < 1e-5, o["name"]


def test_plate_objects_are_the_panels_or_the_printed_bodies(built: Built) -> None:
    _, objects = _read(built.out / f"{built.name}.3mf")
    for o in objects:
        mesh = trimesh.Trimesh(o["vertices"], o["triangles"], process=False)
        assert mesh.is_watertight and mesh.is_winding_consistent, o["name"]
        assert o["closed"], o["name"]
        assert o["vertices"][:, 2].min() >= -1e-6  # on the bed, not under it
    if built.hinge == "flexure":  # one body per sheet: the panels and strips that print as one
        sheets = sorted(set(built.face_sheet.tolist()))
        assert [o["name"] for o in objects] == [f"sheet_{s}" for s in sheets]
        assert [o["rgb"] for o in objects] == _rgb(np.array(sheets))
        total = sum(_mesh_volume(o) for o in objects)
        assert total > _volumes(built.flat).sum()  # the strips add to the panels
    else:
        f = len(built.flat)
        assert [o["name"] for o in objects] == [f"panel_{i}" for i in range(f)]
        assert [o["rgb"] for o in objects] == _rgb(built.face_sheet)
        got = np.array([_mesh_volume(o) for o in objects])
        np.testing.assert_allclose(got, _volumes(built.flat), rtol=1e-4)
        assert abs(min(o["vertices"][:, 2].min() for o in objects)) <= 1e-6


def test_files_are_zips_of_the_3mf_parts_with_fixed_times(built: Built) -> None:
    for path in (built.out / f"{built.name}.3mf", built.out / f"{built.name}_folded.3mf"):
        with zipfile.ZipFile(path) as zf:
            names = [i.filename for i in zf.infolist()]
            assert names == ["[Content_Types].xml", "_rels/.rels", "3D/3dmodel.model"]
            assert {i.date_time for i in zf.infolist()} == {(1980, 1, 1, 0, 0, 0)}
            model = zf.read("3D/3dmodel.model").decode()
            assert re.search(r'<model unit="millimeter"', model)


def _prusa() -> tuple[str, dict[str, str]]:
    """PrusaSlicer's executable and an environment without a display; skip (fail in CI)."""
    exe = shutil.which("prusa-slicer") or shutil.which("prusa-slicer-console")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("PrusaSlicer is not installed in CI (apt-get install prusa-slicer)")
        pytest.skip("prusa-slicer not installed")
    return exe, dict(os.environ, QT_QPA_PLATFORM="offscreen")


def test_prusaslicer_puts_each_folded_panel_on_its_bed(built: Built, tmp_path: Path) -> None:
    """Why the designed state is a file of its own: PrusaSlicer (its ``--ensure-on-bed``, on
    by default, "Lift the object above the bed when it is partially below") and its loading
    move every object of a 3MF build to z = 0 on its own, so the folded panels, as objects of
    a plate, would lose their places. Read from what PrusaSlicer writes back (--export-3mf)."""
    exe, env = _prusa()
    folded = built.out / f"{built.name}_folded.3mf"
    again = tmp_path / "again.3mf"
    result = subprocess.run(
        [exe, "--export-3mf", "--output", str(again), str(folded)],
        env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    with zipfile.ZipFile(again) as zf:
        xml = zf.read("3D/3dmodel.model").decode()
    lows = {}
    for oid, body in re.findall(r'<object id="(\d+)"[^>]*>(.*?)</object>', xml, flags=re.S):
        lows[oid] = min(float(z) for z in re.findall(r'<vertex [^>]*z="([^"]+)"', body))
    items = re.findall(r'<item objectid="(\d+)" transform="([^"]+)"', xml)
    assert len(items) == len(built.designed)
    placed = []
    for oid, transform in items:
        m = np.array(transform.split(), dtype=float)  # 3MF: 3x3 column by column, then t
        np.testing.assert_allclose(m[:9], np.eye(3).ravel(), atol=1e-9)  # moved, not turned
        placed.append(lows[oid] + m[11])
    np.testing.assert_allclose(placed, 0.0, atol=1e-5)  # every panel on the bed
    lowest = built.designed[..., 2].min(axis=1)
    assert np.ptp(lowest) > 0.1  # where the design has them at different heights


def test_plate_slices_in_prusaslicer(built: Built, tmp_path: Path) -> None:
    exe, env = _prusa()
    plate = built.out / f"{built.name}.3mf"
    info = subprocess.run(
        [exe, "--info", str(plate)], env=env, capture_output=True, text=True, timeout=300
    )
    assert info.returncode == 0, info.stdout + info.stderr
    # --info prints one block per object of the build, each with its manifold check
    _, objects = _read(plate)
    assert len(re.findall(r"^manifold = yes$", info.stdout, flags=re.M)) == len(objects)
    assert "manifold = no" not in info.stdout
    gcode = tmp_path / "plate.gcode"
    result = subprocess.run(
        [
            exe, "--export-gcode", "--loglevel", "1",
            "--bed-shape", "0x0,500x0,500x500,0x500", "--center", "250,250",
            "--output", str(gcode), str(plate),
        ],
        env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    text = gcode.read_text()
    assert text.count(";LAYER_CHANGE") >= 2
    assert re.search(r"^G1 .*E[\d.]+", text, flags=re.M)


def test_same_config_same_bytes(built: Built, tmp_path: Path) -> None:
    cfg = next(built.out.parent.glob("*.yaml"))
    assert main(["make", str(cfg), "-o", str(tmp_path), "-q", "--formats", "3mf"]) == 0
    for n in (f"{built.name}.3mf", f"{built.name}_folded.3mf"):
        assert (tmp_path / n).read_bytes() == (built.out / n).read_bytes(), n


@pytest.mark.parametrize("hinge", ["scored", "flexure"])
def test_check_lists_what_make_writes(hinge: str, tmp_path: Path, capsys) -> None:
    """``check`` names the files ``make`` writes: no 3MF for a scored sheet (it is not
    printed), the motion file for every hinge."""
    doc = yaml.safe_load((ROOT / "configs" / "helix_strip.yaml").read_text())
    doc["fabrication"] = {"hinge": hinge, "thickness": 0.5 if hinge == "scored" else 2.0}
    doc.pop("output", None)
    cfg = tmp_path / "design.yaml"
    cfg.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    assert main(["check", str(cfg), "-o", str(out), "--formats", "3mf,glb"]) == 0
    said = re.search(rf"would write to {re.escape(str(out))}: (.*)", capsys.readouterr().out)
    assert said
    assert main(["make", str(cfg), "-o", str(out), "-q", "--formats", "3mf,glb"]) == 0
    wrote = sorted(p.name for p in out.iterdir())
    assert said.group(1).split(", ") == wrote
    printed = ["helix_strip.3mf", "helix_strip_folded.3mf"]
    assert wrote == sorted(["helix_strip_motion.glb"] + ([] if hinge == "scored" else printed))


def test_weld_order_is_canonical(monkeypatch) -> None:
    """Vertices sorted by their text per object (numbers in string order: "10" before
    "9"), triangles from their lowest corner in sorted order, collapsed ones dropped; the
    same whatever the input order and whichever sort the triangles take."""
    from fabgen.export import threemf

    rng = np.random.default_rng(2)
    v = rng.choice([-10.0, -9.5, -0.0000004, 0.0, 9.0, 10.0, 100.25], (40, 3))
    tri = rng.integers(0, 20, (30, 3))
    tri[20:] += 20  # the second object's triangles on its own vertices
    meshes = threemf.Meshes3mf(
        ["a", "b"], np.array([0, 1]), v, np.repeat([0, 1], 20), tri, np.repeat([0, 1], [20, 10])
    )
    rows, tris, row_count, tri_count = threemf.weld(meshes)
    texts = [bytes(r).replace(b"\0", b"").decode() for r in rows]
    for o, (a, b) in enumerate([(0, row_count[0]), (row_count[0], row_count.sum())]):
        own = {
            'x="{:.6f}" y="{:.6f}" z="{:.6f}"'.format(*(np.round(p, 6) + 0.0))
            for p in v[20 * o : 20 * o + 20]
        }
        assert texts[a:b] == sorted(own)
    assert np.all(tris.min(axis=1) == tris[:, 0])
    split = np.cumsum(tri_count)[0]
    for part in (tris[:split], tris[split:]):
        assert [tuple(t) for t in part.tolist()] == sorted(tuple(t) for t in part.tolist())
    shuffled = rng.permutation(20)
    back = np.argsort(shuffled)
    again = threemf.Meshes3mf(
        ["a", "b"], np.array([0, 1]), np.concatenate([v[:20][shuffled], v[20:]]),
        np.repeat([0, 1], 20), np.where(tri < 20, back[np.minimum(tri, 19)], tri),
        np.repeat([0, 1], [20, 10]),
    )  # fmt: skip
    monkeypatch.setattr(threemf, "_KEY_LIMIT", 0)  # lexsort
    for got, want in zip(threemf.weld(again), (rows, tris, row_count, tri_count), strict=True):
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("threads", [2, 3])
def test_files_in_threads_are_the_bytes_of_one(built: Built, threads: int, tmp_path) -> None:
    """The two files written side by side (one thread each) are byte for byte those that
    one thread writes one after the other."""
    from fabgen.export.threemf import threemf_files
    from fabgen.fabrication.solids import panel_names
    from fabgen.fabrication.threads import using_threads

    args = (built.flat, built.designed, panel_names(range(len(built.flat))), built.face_sheet)
    got = {}
    for n in (1, threads):
        (tmp_path / str(n)).mkdir()
        with using_threads(n):
            paths = threemf_files(tmp_path / str(n), "t", *args, PALETTE[:4])
        got[n] = [p.read_bytes() for p in paths]
    assert [p.name for p in paths] == ["t.3mf", "t_folded.3mf"]
    assert got[threads] == got[1]


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_objects_a_few_at_a_time_are_the_bytes_of_all_at_once(
    built: Built, threads: int, tmp_path, monkeypatch
) -> None:
    """Objects welded and printed a few at a time (in 2 or 3 threads, the text made ahead
    of its deflate) give the bytes of all objects at once in one thread."""
    from fabgen.export import threemf
    from fabgen.fabrication.solids import panel_names
    from fabgen.fabrication.threads import using_threads

    args = (built.flat, built.designed, panel_names(range(len(built.flat))), built.face_sheet)
    got = {}
    for chunk in (1 << 30, 3):
        monkeypatch.setattr(threemf, "_CHUNK", chunk)
        (tmp_path / str(chunk)).mkdir()
        with using_threads(1 if chunk > 3 else threads):
            paths = threemf.threemf_files(tmp_path / str(chunk), "t", *args, PALETTE[:4])
        got[chunk] = [p.read_bytes() for p in paths]
    assert got[3] == got[1 << 30]


def test_a_file_failing_in_its_thread_raises(built: Built, tmp_path) -> None:
    from fabgen.export.threemf import threemf_files
    from fabgen.fabrication.solids import panel_names
    from fabgen.fabrication.threads import using_threads

    far = built.designed + 1e10  # beyond what 3MF's text prints: weld refuses it
    with using_threads(2), pytest.raises(ValueError, match="below 4e9 mm"):
        names = panel_names(range(len(built.flat)))
        threemf_files(tmp_path, "t", built.flat, far, names, built.face_sheet, PALETTE[:4])
