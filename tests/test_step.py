"""STEP files through gmsh/OpenCASCADE: a bent plate with a hole built by the test itself.

gmsh is in the ``test`` extra: these tests fail (not skip) without it.
"""

import math
import sys

import numpy as np
import pytest

import graspopt as go
from graspopt import step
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
    loaded = load_mesh(tmp_path / f"bent.{suffix}", units="mm")  # a STEP file states its own unit
    info = loaded.info
    assert info["format"] == suffix and info["units"].startswith("m (from the STEP file)")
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
