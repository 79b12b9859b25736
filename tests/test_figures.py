"""Tests of graspopt.figures: GLB and PNG export of a part, its clamps and the cell."""

import sys

import numpy as np
import pytest
import trimesh

import graspopt as go


def plate():
    vertices = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    return go.Part(trimesh.Trimesh(vertices, [[0, 1, 2], [0, 2, 3]]), thickness=0.002)


def grasp(*points):
    return go.Grasp(np.array(points, float), [[0, 0, 1]] * len(points))


TABLE = trimesh.creation.box(extents=(0.5, 0.5, 0.1), transform=trimesh.transformations.translation_matrix([0.5, 0.5, -0.2]))


def test_scene_holds_part_posed_clamps_obstacles_and_keep_out():
    part = plate()
    cons = go.Constraints(obstacles=[TABLE], keep_out=[go.SphereRegion([0.5, 0.9, 0], 0.05)])
    g = grasp([0.5, 0.05, 0], [0.95, 0.5, 0], [0.5, 0.5, 0])  # the last is out of reach
    scene = go.clamp_scene(part, g, cons)
    assert sorted(scene.geometry) == ["clamp_0", "clamp_1", "clamp_2", "keep_out_0", "obstacle_0", "part"]
    # the clamp at (0.5, 0.05) approaches along +y: 0.16 m of throat and body behind the contact
    lo, hi = scene.geometry["clamp_0"].bounds
    assert np.allclose([lo[1], hi[1]], [0.05 - 0.16, 0.05 + 0.01])
    assert np.allclose([lo[2], hi[2]], [-0.05, 0.05])
    assert scene.geometry["clamp_0"].metadata["rgba"] == go.figures.SCENE_COLORS["clamp"]
    assert scene.geometry["clamp_2"].metadata["rgba"] == go.figures.SCENE_COLORS["clamp_violating"]
    assert np.allclose(scene.geometry["obstacle_0"].bounds, TABLE.bounds)
    assert np.allclose(scene.geometry["part"].vertices, part.mesh.vertices)


def test_glb_round_trip(tmp_path):
    part = plate()
    scene = go.clamp_scene(part, grasp([0.5, 0.05, 0], [0.95, 0.5, 0]), go.Constraints(obstacles=[TABLE]))
    path = go.save_scene(tmp_path / "grasp.glb", part, grasp([0.5, 0.05, 0], [0.95, 0.5, 0]), go.Constraints(obstacles=[TABLE]))
    loaded = trimesh.load(path, force="scene")
    assert sorted(loaded.geometry) == sorted(scene.geometry)
    for name, mesh in scene.geometry.items():
        dumped = loaded.geometry[name]
        assert len(dumped.faces) == len(mesh.faces)
    assert np.allclose(loaded.bounds, scene.bounds, atol=1e-6)


def test_png_export(tmp_path):
    pytest.importorskip("matplotlib")
    path = go.save_scene(tmp_path / "grasp.png", plate(), grasp([0.5, 0.05, 0], [0.95, 0.5, 0]))
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_clamp_model_figure(tmp_path):
    pytest.importorskip("matplotlib")
    figure = go.plot_clamp_model(go.ClampModel.small(), path=tmp_path / "clamp.png")
    assert len(figure.axes) == 2 and (tmp_path / "clamp.png").stat().st_size > 10_000


def test_missing_matplotlib_says_how_to_get_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)  # a broken install: it is a dependency
    with pytest.raises(ImportError, match=r"pip install matplotlib"):
        go.plot_scene(plate())
    with pytest.raises(ImportError, match=r"pip install matplotlib"):
        go.plot_clamp_model()


def test_bad_input(tmp_path):
    part = plate()
    with pytest.raises(ValueError, match="path"):
        go.save_scene(tmp_path / "grasp.obj", part)
    with pytest.raises(ValueError, match="part"):
        go.clamp_scene(part.mesh)
    with pytest.raises(ValueError, match="grasp"):
        go.clamp_scene(part, go.Grasp(np.zeros((2, 2, 3)) + [[0.5, 0.05, 0], [0.9, 0.5, 0]], np.tile([0, 0, 1.0], (2, 2, 1))))
    with pytest.raises(ValueError, match="constraints"):
        go.clamp_scene(part, constraints=go.ClampModel())
    with pytest.raises(ValueError, match="clamp"):
        go.plot_clamp_model(clamp="large")


def tilted_plate():
    """A 2 m x 1 m plate lying in the x-z plane (its normal along y), turned 30 degrees about y."""
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    corners = np.array([[0, 0, 0], [2, 0, 0], [2, 0, 1], [0, 0, 1]], float) @ np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]]).T
    return go.Part(trimesh.Trimesh(corners, [[0, 1, 2], [0, 2, 3]]).subdivide().subdivide(), thickness=0.002)


def test_principal_axes_put_the_top_view_along_the_sheet_normal():
    part = tilted_plate()
    axes, center = go.figures.principal_axes(part)
    assert np.allclose(axes @ axes.T, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(axes), 1.0)
    assert np.isclose(abs(axes[2] @ [0, 1, 0]), 1.0)  # the normal of the x-z plate
    assert np.isclose(abs(axes[0] @ [np.cos(np.pi / 6), 0, np.sin(np.pi / 6)]), 1.0)  # its 2 m side
    assert np.allclose(center, part.mesh.area_faces @ part.mesh.triangles_center / part.area)


def _label_boxes(figure):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    renderer = canvas.get_renderer()
    # the label boxes themselves (an annotation's own extent includes its leader line)
    return [text.get_bbox_patch().get_window_extent(renderer) for ax in figure.axes for text in ax.texts
            if ":" in text.get_text()]


def test_plan_views_label_every_clamp_outside_the_part_without_overlaps():
    part = tilted_plate()
    points = np.array([[0.2, 0, 0.1], [0.25, 0, 0.12], [0.3, 0, 0.1], [1.0, 0, 0.5]]) @ np.array(
        [[np.cos(np.pi / 6), 0, -np.sin(np.pi / 6)], [0, 1, 0], [np.sin(np.pi / 6), 0, np.cos(np.pi / 6)]]).T
    g = go.Grasp(points, [[0, 1, 0]] * 4)
    figure = go.figures.plot_views(part, g, closing=[1.0, 2.0, 3.0, 4.0], units="mm")
    boxes = _label_boxes(figure)
    assert len(boxes) == 4 * len(go.figures.VIEWS)  # four labels in every view
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not a.overlaps(b), "two clamp labels overlap"
    top = figure.axes[0]
    assert top.get_xlabel() == "axis 1 [mm]" and top.get_ylabel() == "axis 2 [mm]"
    assert top.get_xlim()[1] - top.get_xlim()[0] > 2000  # the plate is 2000 mm long in the top view


def test_a_field_needs_the_stress_result():
    with pytest.raises(ValueError, match="stress result"):
        go.figures.plot_views(plate(), field="stress")
    with pytest.raises(ValueError, match="field"):
        go.figures.plot_views(plate(), field="temperature")
    with pytest.raises(ValueError, match="views"):
        go.figures.plot_views(plate(), views=("from above",))
