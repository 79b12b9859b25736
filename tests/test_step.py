"""STEP files through gmsh/OpenCASCADE: a bent plate with a hole built by the test itself.

gmsh is in the ``test`` extra: these tests fail (not skip) without it.
"""

import math
import re
import sys

import numpy as np
import pytest

import graspopt as go
from graspopt import step
from graspopt import meshfile
from graspopt.meshfile import load_mesh


def bent_plate_step(path, leg_x=120.0, leg_y=80.0, t=2.0, width=60.0, radius=4.0, hole=12.0):
    """A 90-degree bent sheet (inner radius ``radius``) with a round hole in one flange; sizes
    in mm, the model built in metres (OpenCASCADE's unit is process-wide: graspopt reads in
    metres, so every gmsh session here works in metres too)."""
    import gmsh

    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setString("Geometry.OCCTargetUnit", "M")
        occ = gmsh.model.occ
        leg_x, leg_y, t, width, radius, hole = (x * 1e-3 for x in (leg_x, leg_y, t, width, radius, hole))
        big = radius + t
        flange_x = occ.addBox(big, 0, 0, leg_x - big, t, width)
        flange_y = occ.addBox(0, big, 0, t, leg_y - big, width)
        outer = occ.addCylinder(big, big, 0, 0, 0, width, big, angle=math.pi / 2)
        occ.rotate([(3, outer)], big, big, 0, 0, 0, 1, math.pi)
        inner = occ.addCylinder(big, big, 0, 0, 0, width, radius)
        bend, _ = occ.cut([(3, outer)], [(3, inner)])
        sheet, _ = occ.fuse([(3, flange_x)], [(3, flange_y)] + bend)
        drill = occ.addCylinder(0.07, -1e-3, width / 2, 0, t + 2e-3, 0, hole / 2)
        occ.cut(sheet, [(3, drill)])
        occ.synchronize()
        gmsh.write(str(path))
    finally:
        gmsh.finalize()
    mid_length = (leg_x - big) + (leg_y - big) + math.pi / 2 * (radius + t / 2)
    area = mid_length * width - math.pi * (hole / 2) ** 2
    return area, 2 * (mid_length + width) + math.pi * hole  # m^2, m


@pytest.mark.parametrize("suffix", ["step", "stp"])
def test_step_bent_plate_is_a_thin_solid(tmp_path, suffix):
    area, boundary = bent_plate_step(tmp_path / f"bent.{suffix}")
    loaded = load_mesh(tmp_path / f"bent.{suffix}", units="mm")  # the unit the STEP file states
    info = loaded.info
    assert info["format"] == suffix and info["units"] == "mm" and info["units_source"] == "the STEP file"
    assert info["kind"] == "thin_solid" and info["bodies"] == 1
    assert loaded.thickness == pytest.approx(2.0e-3, rel=1e-3)
    assert loaded.mesh.area == pytest.approx(area, rel=2e-3)
    # the free edges, where clamps slide on: the outline and the hole of the mid-surface
    assert info["free_edges"] > 0
    assert info["free_edge_length"] == pytest.approx(boundary, rel=0.01)
    part = go.Part.from_file(tmp_path / f"bent.{suffix}", thickness=2.0, units="mm")
    assert part.thickness == pytest.approx(2e-3) and np.all(np.isfinite(part.edge_distance(part.face_centroids)))


def test_step_errors(tmp_path, monkeypatch):
    (tmp_path / "bad.step").write_text("ISO-10303-21;\nthis is not STEP\n")
    with pytest.raises(ValueError, match="bad.step: not a readable STEP file"):
        load_mesh(tmp_path / "bad.step")
    monkeypatch.setitem(sys.modules, "gmsh", None)  # as if gmsh were not installed
    with pytest.raises(ImportError, match=r"graspopt\[cad\]"):
        step.read_step(tmp_path / "bad.step")


def test_sheet_metal_channel_meshes_within_the_estimate_with_its_area_and_thickness(tmp_path):
    expected = step.sheet_metal_step(tmp_path / "channel.step")
    vertices, faces = step.read_step(tmp_path / "channel.step")
    # sizes from the part: about 40 edges along the diagonal, holes with 12 segments, no runaway
    assert 2_000 < len(faces) < 30_000
    loaded = load_mesh(tmp_path / "channel.step")
    assert loaded.info["kind"] == "thin_solid" and loaded.info["bodies"] == 1
    assert loaded.info["units"] == "mm" and loaded.info["units_source"] == "the STEP file"
    assert loaded.thickness == pytest.approx(expected["thickness"], rel=1e-3)
    # the holes' and bends' circles are 12-gons: the area is exact to their chords (< 0.5 %)
    assert loaded.mesh.area == pytest.approx(expected["area"], rel=5e-3)
    assert np.allclose(loaded.mesh.extents, [0.118, 0.059, 0.3], rtol=1e-3)  # the mid-surface


@pytest.mark.parametrize("units", ["in", "m"])
def test_the_same_step_in_other_units_is_the_same_part(tmp_path, units):
    step.sheet_metal_step(tmp_path / "mm.step")
    step.sheet_metal_step(tmp_path / f"{units}.step", units=units)
    assert step.step_length_unit(tmp_path / "mm.step") == ("mm", 1e-3)
    assert step.step_length_unit(tmp_path / f"{units}.step") == (units, go.unit_scale(units))
    # the numbers in the files differ by the unit (the channel's 300 mm length along z)
    def longest(path):
        points = re.findall(r"CARTESIAN_POINT\('',\(([^,)]+),([^,)]+),([^,)]+)\)\)", path.read_text())
        return max(float(z) for _, _, z in points)

    assert longest(tmp_path / "mm.step") == pytest.approx(300.0)
    assert longest(tmp_path / f"{units}.step") == pytest.approx(0.3 / go.unit_scale(units))
    reference = load_mesh(tmp_path / "mm.step")
    other = load_mesh(tmp_path / f"{units}.step")
    assert other.info["units"] == units
    assert other.thickness == pytest.approx(reference.thickness, rel=1e-6)
    assert other.mesh.area == pytest.approx(reference.mesh.area, rel=1e-3)  # meshed anew: same sizes
    assert np.allclose(other.mesh.bounds, reference.mesh.bounds, atol=1e-6)
    assert load_mesh(tmp_path / f"{units}.step", units=units).mesh.area == pytest.approx(other.mesh.area)


def test_units_other_than_the_step_files_own_are_an_error(tmp_path):
    step.sheet_metal_step(tmp_path / "part.step")
    with pytest.raises(ValueError, match=r"units: 'in' conflicts with the unit part.step states \(mm: a STEP file "
                                         r"carries its unit\); leave units out or pass units='mm' \(command line: drop --units, or --units mm\)"):
        load_mesh(tmp_path / "part.step", units="in")
    with pytest.raises(ValueError, match="conflicts"):
        go.Part.from_file(tmp_path / "part.step", units="m")


def test_step_triangle_estimate_coarsens_before_meshing(tmp_path, monkeypatch):
    step.sheet_metal_step(tmp_path / "part.step")
    default = len(step.read_step(tmp_path / "part.step")[1])
    monkeypatch.setattr(step, "STEP_MAX_TRIANGLES", default // 3)
    coarse = len(step.read_step(tmp_path / "part.step")[1])
    assert coarse <= 1.2 * (default // 3) < default
    monkeypatch.setattr(step, "STEP_MAX_TRIANGLES", 50)  # below what the holes alone need
    with pytest.raises(ValueError, match="would mesh into about .* triangles .*STEP_MAX_TRIANGLES = 50"):
        step.read_step(tmp_path / "part.step")


def test_an_implausible_step_is_refused_naming_its_own_unit(tmp_path):
    # a 300 mm channel whose export states metres: a 300 m part
    step.sheet_metal_step(tmp_path / "big.step")
    text = (tmp_path / "big.step").read_text()
    (tmp_path / "big.step").write_text(text.replace("SI_UNIT(.MILLI.,.METRE.)", "SI_UNIT($,.METRE.)"))
    with pytest.raises(meshfile.UnitsError, match="the STEP file states metres: read so this is a 2000 mm thick") as caught:
        load_mesh(tmp_path / "big.step")
    assert "probably in millimetres" in str(caught.value) and "fix the export's unit" in str(caught.value)
    assert load_mesh(tmp_path / "big.step", trust_units=True).thickness == pytest.approx(2.0, rel=1e-3)


def test_a_file_gmsh_cannot_mesh_is_healed_and_meshed_again(tmp_path, monkeypatch):
    step.sheet_metal_step(tmp_path / "part.step")
    calls = []
    original = step._import_and_mesh

    def failing_unhealed(gmsh, path, mesh_size, heal):
        calls.append(heal)
        if not heal:
            gmsh.model.add("unhealed")
            raise step._MeshingFailed("Impossible to mesh periodic surface 24")
        return original(gmsh, path, mesh_size, heal)

    monkeypatch.setattr(step, "_import_and_mesh", failing_unhealed)
    vertices, faces = step.read_step(tmp_path / "part.step")
    assert calls == [False, True] and len(faces) > 1000
    monkeypatch.setattr(step, "_import_and_mesh", lambda *args, **kwargs: (_ for _ in ()).throw(
        step._MeshingFailed("Impossible to mesh periodic surface 7")))
    with pytest.raises(ValueError, match=r"part.step: gmsh could not mesh the STEP surfaces, even healed "
                                         r"\(Impossible to mesh periodic surface 7\)"):
        step.read_step(tmp_path / "part.step")
