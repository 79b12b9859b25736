"""Keep-outs and obstacles from text (graspopt.cell), and their way through plan and the CLI."""

import numpy as np
import pytest
import trimesh

import graspopt as go
from graspopt.cell import cell_constraints, keep_out_region, obstacle_mesh


def _plate():
    plate = trimesh.Trimesh([[0, 0, 0], [0.4, 0, 0], [0.4, 0.3, 0], [0, 0.3, 0]], [[0, 1, 2], [0, 2, 3]])
    return go.Part(plate.subdivide().subdivide(), thickness=0.002)


def test_box_and_sphere_specs_in_units():
    box = keep_out_region("box:0,0,-1,100,50,1", units="mm")
    assert isinstance(box, go.BoxRegion) and np.allclose(box.hi, [0.1, 0.05, 0.001])
    ball = keep_out_region("sphere:10,20,0,5", units="cm")
    assert isinstance(ball, go.SphereRegion) and np.allclose(ball.center, [0.1, 0.2, 0]) and ball.radius == pytest.approx(0.05)
    for bad, match in [("box:1,2,3", "6"), ("sphere:0,0,0,-1", "radius"), ("box:1,1,1,0,0,0", "keep-out"),
                       ("", "keep-out"), ("nothing.stl", "mesh keep-out needs the part")]:
        with pytest.raises(ValueError, match=match):
            keep_out_region(bad)


def test_mesh_keep_out_is_the_faces_inside_a_closed_volume(tmp_path):
    part = _plate()
    zone = trimesh.creation.box(extents=[0.21, 0.21, 0.1])
    zone.apply_translation([0.1, 0.1, 0])  # covers x, y in [-0.005, 0.205] (no centroid on its faces)
    zone.export(tmp_path / "zone.stl")
    faces = keep_out_region("zone.stl", part, base=tmp_path)
    centres = part.mesh.triangles_center
    inside = (centres[:, 0] < 0.205) & (centres[:, 1] < 0.205)
    assert 0 < inside.sum() < len(centres)
    assert set(faces.tolist()) == set(np.flatnonzero(inside).tolist())
    open_mesh = trimesh.Trimesh(zone.vertices, zone.faces[:-2])
    open_mesh.export(tmp_path / "open.stl")
    with pytest.raises(ValueError, match="not closed"):
        keep_out_region(str(tmp_path / "open.stl"), part)
    with pytest.raises(ValueError, match="no such mesh file"):
        obstacle_mesh(tmp_path / "missing.stl")


def test_cell_constraints_and_plan_keep_the_clamp_choice(tmp_path):
    part = _plate()
    assert cell_constraints() is None
    base = trimesh.creation.box(extents=[1.0, 1.0, 0.05])
    base.apply_translation([0.2, 0.15, -0.2])
    base.export(tmp_path / "base.stl")
    cell = cell_constraints(["box:-1,-1,-1,0.15,1,1"], [tmp_path / "base.stl"], part)
    assert len(cell.obstacles) == 1 and len(cell.keep_out_regions) == 1
    result = go.plan(part, 3, method="sample", m=40, constraints=cell, stress=False)
    assert result.feasibility is not None
    assert np.all(result.grasp.points[:, 0] > 0.15)  # the keep-out is honoured
    automatic = go.plan(part, 3, method="sample", m=40, stress=False)
    assert result.clamp_model == automatic.clamp_model  # the same automatic clamp choice (not the default model)
    assert result.clamp_model != go.ClampModel()
