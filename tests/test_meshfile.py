import struct
import warnings

import numpy as np
import pytest
import shapely
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import graspopt as go
from graspopt import meshfile
from graspopt.meshfile import MeshWarning, load_mesh

def write_obj(path, vertices, faces):
    lines = [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in np.asarray(vertices, dtype=float)]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


def grid_plate(nx=4, ny=3, size=(300.0, 200.0)):
    """Open flat plate in the z=0 plane, (nx x ny) squares split in two, consistent winding."""
    xs, ys = np.linspace(0, size[0], nx + 1), np.linspace(0, size[1], ny + 1)
    vertices = np.array([[x, y, 0.0] for y in ys for x in xs])
    faces = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            b, c, d = a + 1, a + nx + 2, a + nx + 1
            faces += [[a, b, c], [a, c, d]]
    return vertices, np.array(faces)


def load_quietly(path, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any MeshWarning fails the test
        return load_mesh(path, **kwargs)


def kept_skin_components(mesh):
    return len(trimesh.graph.connected_components(mesh.face_adjacency, nodes=np.arange(len(mesh.faces))))


def max_edge_use(mesh):
    return np.unique(mesh.edges_sorted, axis=0, return_counts=True)[1].max()


# -- closed thin solids made in the test ----------------------------------------------------


def test_extruded_plate_with_hole_is_a_thin_solid(tmp_path):
    outline = shapely.box(0, 0, 300, 200).difference(shapely.Point(120, 90).buffer(40, quad_segs=16))
    solid = trimesh.creation.extrude_polygon(outline, height=2.0)
    solid.export(tmp_path / "plate.stl")
    loaded = load_quietly(tmp_path / "plate.stl", units="mm")
    info = loaded.info
    assert info["kind"] == "thin_solid" and info["skins"] == 2 and info["bodies"] == 1
    assert loaded.thickness == pytest.approx(2.0e-3, rel=0.05)
    assert info["thickness_source"] == "estimated"
    # one skin: the outline's area, bounded by the outline's edges (outer ring and hole);
    # tolerances are those of the float32 coordinates STL stores
    assert loaded.mesh.area == pytest.approx(outline.area * 1e-6, rel=1e-6)
    boundary = outline.exterior.length + sum(ring.length for ring in outline.interiors)
    assert info["free_edge_length"] == pytest.approx(boundary * 1e-3, rel=1e-6)
    assert info["rim_area"] == pytest.approx(boundary * 2.0 * 1e-6, rel=1e-6)
    # a flat part keeps the skin facing the positive end of the sheet-normal axis
    assert np.allclose(loaded.mesh.face_normals, [0, 0, 1])
    assert np.allclose(loaded.mesh.vertices[:, 2], 2.0e-3)
    assert kept_skin_components(loaded.mesh) == 1


def l_profile(leg_x, leg_y, t, inner_radius, segments=8):
    """Cross-section of a sheet bent 90 degrees: legs along +x and +y from a bend at the origin."""
    if inner_radius == 0:
        return shapely.box(0, 0, leg_x, t).union(shapely.box(0, 0, t, leg_y))
    big = inner_radius + t
    angles = np.linspace(1.5 * np.pi, np.pi, segments + 1)
    inner = big + inner_radius * np.c_[np.cos(angles), np.sin(angles)]
    outer = big + big * np.c_[np.cos(angles[::-1]), np.sin(angles[::-1])]
    ring = np.vstack([[[leg_x, 0], [leg_x, t]], inner, [[t, leg_y], [0, leg_y]], outer])
    return shapely.Polygon(ring)


@pytest.mark.parametrize("inner_radius", [0.0, 3.0])
def test_bent_thin_solid_keeps_the_outer_skin(tmp_path, inner_radius):
    leg_x, leg_y, t, width, segments = 120.0, 80.0, 2.0, 60.0, 8
    profile = l_profile(leg_x, leg_y, t, inner_radius, segments)
    solid = trimesh.creation.extrude_polygon(profile, height=width)
    solid.export(tmp_path / "bent.stl")
    loaded = load_quietly(tmp_path / "bent.stl", units="mm")
    assert loaded.info["kind"] == "thin_solid"
    assert loaded.thickness == pytest.approx(t * 1e-3, rel=0.05)
    # outer skin: the two straight legs plus the (faceted) outer arc of the bend, or, for a
    # sharp fold, the full outer legs including the corner strip
    big = inner_radius + t
    if inner_radius == 0:
        outer_length = leg_x + leg_y
    else:
        arc = 2 * big * np.sin(np.pi / 4 / segments) * segments
        outer_length = (leg_x - big) + (leg_y - big) + arc
    assert loaded.mesh.area == pytest.approx(outer_length * width * 1e-6, rel=1e-6)
    # outward normals of the outer skin point away from the bend's centre (-x, -y side)
    centre = np.array([big, big]) * 1e-3
    radial = loaded.mesh.triangles_center[:, :2] - centre
    assert np.all(np.abs(loaded.mesh.face_normals[:, 2]) < 1e-9)
    assert np.all((loaded.mesh.face_normals[:, :2] * radial).sum(axis=1) > 0)
    assert kept_skin_components(loaded.mesh) == 1
    assert loaded.info["free_edges"] > 0 and max_edge_use(loaded.mesh) == 2


@settings(max_examples=15, deadline=None)
@given(
    length=st.floats(50, 2000),
    aspect=st.floats(0.1, 1.0),
    thickness=st.floats(0.5, 6.0),
    seed=st.integers(0, 2**31),
)
def test_thickness_and_area_recovered_for_any_plate_pose(tmp_path_factory, length, aspect, thickness, seed):
    width = max(length * aspect, 10 * thickness)
    solid = trimesh.creation.box([length, width, thickness])
    transform = np.eye(4)
    transform[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    transform[:3, 3] = np.random.default_rng(seed).uniform(-500, 500, 3)
    solid.apply_transform(transform)
    path = write_obj(tmp_path_factory.mktemp("pose") / "plate.obj", solid.vertices, solid.faces)
    loaded = load_quietly(path, units="mm")
    assert loaded.info["kind"] == "thin_solid"
    assert loaded.thickness == pytest.approx(thickness * 1e-3, rel=1e-6)
    assert loaded.mesh.area == pytest.approx(length * width * 1e-6, rel=1e-6)


def test_open_surface_keeps_given_or_default_thickness(tmp_path):
    path = write_obj(tmp_path / "sheet.obj", *grid_plate())
    loaded = load_quietly(path, units="mm")
    assert loaded.info["kind"] == "open_surface" and loaded.info["skins"] == 1
    assert loaded.thickness is None and loaded.info["thickness_source"] == "default"
    assert go.Part.from_file(path, units="mm").thickness == go.DEFAULT_THICKNESS
    part = go.Part.from_file(path, units="mm", thickness=1.5)
    assert part.thickness == pytest.approx(1.5e-3)
    assert part.area == pytest.approx(0.06)


def test_given_thickness_overrides_the_estimate(tmp_path):
    trimesh.creation.box([300, 200, 2]).export(tmp_path / "plate.stl")
    close = load_quietly(tmp_path / "plate.stl", units="mm", thickness=2.2)
    assert close.thickness == pytest.approx(2.2e-3) and close.info["thickness_source"] == "given"
    assert close.info["thickness_estimate"] == pytest.approx(2.0e-3)
    with pytest.warns(MeshWarning, match="differs from the estimated"):
        far = load_mesh(tmp_path / "plate.stl", units="mm", thickness=5.0)
    assert far.thickness == pytest.approx(5.0e-3)
    with pytest.raises(ValueError, match="thickness"):
        load_mesh(tmp_path / "plate.stl", units="mm", thickness=400.0)


def test_closed_solid_that_is_not_thin_is_kept_whole(tmp_path):
    trimesh.creation.box([100, 80, 60]).export(tmp_path / "block.stl")
    with pytest.warns(MeshWarning, match="not a thin sheet"):
        loaded = load_mesh(tmp_path / "block.stl", units="mm")
    assert loaded.info["kind"] == "closed_solid"
    assert loaded.info["free_edges"] == 0 and len(loaded.mesh.faces) == 12


# -- validation ---------------------------------------------------------------------------


def test_missing_file(tmp_path):
    with pytest.raises(ValueError, match="no such mesh file"):
        load_mesh(tmp_path / "nowhere.stl")
    with pytest.raises(FileNotFoundError):
        go.Part.from_file(tmp_path / "nowhere.stl")


def test_not_a_mesh(tmp_path):
    (tmp_path / "notes.txt").write_text("v 0 0 0\n")
    with pytest.raises(ValueError, match="unsupported format 'txt'"):
        load_mesh(tmp_path / "notes.txt")
    (tmp_path / "bad.ply").write_text("this is not a mesh\n")
    with pytest.raises(ValueError, match="not a readable PLY mesh"):
        load_mesh(tmp_path / "bad.ply")
    (tmp_path / "bad.glb").write_bytes(b"\x00" * 64)
    with pytest.raises(ValueError, match="not a readable GLB mesh"):
        load_mesh(tmp_path / "bad.glb")
    trimesh.PointCloud(np.random.default_rng(0).random((20, 3))).export(tmp_path / "cloud.ply")
    with pytest.raises(ValueError, match="no triangle mesh"):
        load_mesh(tmp_path / "cloud.ply")


def test_empty_mesh(tmp_path):
    (tmp_path / "empty.stl").write_bytes(b"\0" * 80 + struct.pack("<I", 0))
    with pytest.raises(ValueError, match="empty"):
        load_mesh(tmp_path / "empty.stl")


def test_nan_vertices(tmp_path):
    vertices, faces = grid_plate()
    vertices[5, 1] = np.nan
    with pytest.raises(ValueError, match="1 vertices have NaN"):
        load_mesh(write_obj(tmp_path / "nan.obj", vertices, faces))


def test_several_bodies(tmp_path):
    small = trimesh.creation.box([100, 50, 2])
    large = trimesh.creation.box([300, 200, 2])
    large.apply_translation([0, 0, 100])
    trimesh.util.concatenate([small, large]).export(tmp_path / "two.stl")
    with pytest.raises(ValueError, match="2 disconnected bodies.*body='largest'"):
        load_mesh(tmp_path / "two.stl", units="mm")
    with pytest.warns(MeshWarning, match="largest of 2 bodies"):
        loaded = load_mesh(tmp_path / "two.stl", units="mm", body="largest")
    assert loaded.info["bodies"] == 2
    assert loaded.mesh.area == pytest.approx(0.06)


def test_degenerate_and_duplicate_faces_are_dropped(tmp_path):
    vertices, faces = grid_plate(nx=2, ny=1)
    midpoint = len(vertices)
    vertices = np.vstack([vertices, [75.0, 0.0, 0.0]])  # on the edge from vertex 0 to vertex 1
    bad = np.vstack([faces, [[0, midpoint, 1]], [[0, 1, 1]], faces[:1]])
    path = write_obj(tmp_path / "bad.obj", vertices, bad)
    with pytest.warns(MeshWarning) as record:
        loaded = load_mesh(path, units="mm")
    messages = " ".join(str(w.message) for w in record)
    assert "dropped 2 degenerate" in messages and "dropped 1 duplicate" in messages
    assert len(loaded.mesh.faces) == len(faces)
    assert loaded.mesh.area == pytest.approx(0.06)
    assert np.all(loaded.mesh.area_faces > 0)


def test_non_manifold_edges_warn(tmp_path):
    vertices = [[0, 0, 0], [100, 0, 0], [50, 80, 0], [50, -80, 0], [50, 0, 80]]
    faces = [[0, 1, 2], [1, 0, 3], [0, 1, 4]]  # a fin: three faces on edge 0-1
    with pytest.warns(MeshWarning, match="1 non-manifold edges"):
        loaded = load_mesh(write_obj(tmp_path / "fin.obj", vertices, faces), units="mm")
    assert loaded.info["non_manifold_edges"] == 1


def test_inconsistent_winding_is_fixed(tmp_path):
    vertices, faces = grid_plate()
    faces[[1, 4, 7]] = faces[[1, 4, 7], ::-1]
    with pytest.warns(MeshWarning, match="3 faces flipped"):
        loaded = load_mesh(write_obj(tmp_path / "flipped.obj", vertices, faces), units="mm")
    assert loaded.mesh.is_winding_consistent
    normal_z = loaded.mesh.face_normals[:, 2]
    assert np.allclose(np.abs(normal_z), 1) and len(np.unique(np.sign(normal_z))) == 1


def test_flipped_faces_of_a_closed_thin_solid(tmp_path):
    box = trimesh.creation.box([300, 200, 2])
    faces = box.faces.copy()
    faces[[0, 5]] = faces[[0, 5], ::-1]
    with pytest.warns(MeshWarning, match="faces flipped"):
        loaded = load_mesh(write_obj(tmp_path / "box.obj", box.vertices, faces), units="mm")
    assert loaded.info["kind"] == "thin_solid"
    assert loaded.thickness == pytest.approx(2e-3)
    assert np.allclose(loaded.mesh.face_normals, [0, 0, 1])


def test_inward_normals_of_a_closed_mesh_are_inverted(tmp_path):
    box = trimesh.creation.box([300, 200, 2])
    loaded = load_quietly(write_obj(tmp_path / "inside_out.obj", box.vertices, box.faces[:, ::-1]), units="mm")
    assert "inverted" in " ".join(loaded.info["repairs"])
    assert loaded.info["kind"] == "thin_solid"
    top = loaded.mesh.vertices[:, 2].mean()
    assert top == pytest.approx(1e-3) and np.allclose(loaded.mesh.face_normals, [0, 0, 1])


@pytest.mark.parametrize(
    "size, units, hint",
    [(355.6, "m", "units='mm'"), (0.3, "mm", "units='m'")],
)
def test_absurd_size_for_the_units_warns_with_a_hint(tmp_path, size, units, hint):
    path = write_obj(tmp_path / "plate.obj", *grid_plate(size=(size, size * 0.6)))
    with pytest.warns(MeshWarning, match=f"implausible.*{hint}"):
        load_mesh(path, units=units)


def test_too_many_faces(tmp_path, monkeypatch):
    path = write_obj(tmp_path / "plate.obj", *grid_plate(nx=10, ny=10))  # 200 faces
    with pytest.raises(ValueError, match=r"200 faces is more than the limit of 100 \(max_faces.*max_faces= \(Python\) or --max-faces"):
        load_mesh(path, units="mm", max_faces=100)
    assert len(load_quietly(path, units="mm", max_faces=200).mesh.faces) == 200
    monkeypatch.setattr(meshfile, "MAX_FACES", 150)
    with pytest.raises(ValueError, match="MAX_FACES"):
        load_mesh(path, units="mm")
    assert meshfile.MAX_FACES == 150 and isinstance(go.meshfile.MAX_FACES, int)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"units": "furlong"}, "units"),
        ({"body": "all"}, "body"),
        ({"max_faces": 0}, "max_faces"),
        ({"max_faces": 2.5}, "max_faces"),
        ({"thickness": -1.0}, "thickness"),
        ({"thickness": float("nan")}, "thickness"),
    ],
)
def test_bad_arguments_name_the_argument(tmp_path, kwargs, name):
    path = write_obj(tmp_path / "plate.obj", *grid_plate())
    with pytest.raises(ValueError, match=name):
        load_mesh(path, **kwargs)


# -- formats and units --------------------------------------------------------------------


@pytest.mark.parametrize("suffix", meshfile.MESH_FORMATS)
def test_every_format_reads_the_same_part(tmp_path, suffix):
    box = trimesh.creation.box([300, 200, 2])
    box.apply_translation([150, 100, 1])
    box.export(tmp_path / f"plate.{suffix}")
    loaded = load_quietly(tmp_path / f"plate.{suffix}", units="mm")
    assert loaded.name == "plate"
    assert loaded.info["format"] == suffix
    assert loaded.thickness == pytest.approx(2e-3)
    assert np.allclose(loaded.mesh.bounds, [[0, 0, 2e-3], [0.3, 0.2, 2e-3]])


def test_scene_transforms_are_applied(tmp_path):
    scene = trimesh.Scene()
    shift = trimesh.transformations.translation_matrix
    scene.add_geometry(trimesh.creation.box([300, 200, 2]), transform=shift([1000, 0, 0]))
    scene.export(tmp_path / "scene.glb")
    loaded = load_quietly(tmp_path / "scene.glb", units="mm")
    assert loaded.mesh.vertices[:, 0].mean() == pytest.approx(1.0)
    scene.add_geometry(trimesh.creation.box([300, 200, 2]), transform=shift([0, 0, 500]))
    scene.export(tmp_path / "two.glb")
    with pytest.raises(ValueError, match="2 disconnected bodies"):
        load_mesh(tmp_path / "two.glb", units="mm")


@pytest.mark.parametrize("units", ["m", "cm", "in"])
def test_units_round_trip(tmp_path, units):
    outline = shapely.Polygon([(0, 0), (400, 0), (400, 150), (250, 260), (0, 260)])
    outline = outline.difference(shapely.box(50, 50, 120, 90))
    solid = trimesh.creation.extrude_polygon(outline, height=2.0)
    solid.export(tmp_path / "part_mm.stl")
    solid.apply_scale(1e-3 / go.unit_scale(units))
    solid.export(tmp_path / f"part_{units}.stl")
    in_mm = go.Part.from_file(tmp_path / "part_mm.stl", units="mm")
    other = go.Part.from_file(tmp_path / f"part_{units}.stl", units=units)
    assert other.thickness == pytest.approx(in_mm.thickness, rel=1e-6)
    assert other.area == pytest.approx(in_mm.area, rel=1e-6)
    assert np.allclose(other.lengths, in_mm.lengths, rtol=1e-6)
    assert np.allclose(np.sort(other.mesh.vertices, axis=0), np.sort(in_mm.mesh.vertices, axis=0), atol=1e-9)
    assert np.allclose(other.center_mass, in_mm.center_mass, atol=1e-9)


# -- the real CAD exports -------------------------------------------------------------------

# thickness from SOURCES.md: 1/8" plate, 1 mm L-bracket, ~3 mm U-bracket; the fender's is not
# stated, only that it is sheet metal
REAL = [
    ("tray_bottom_plate_mm.stl", "mm", "single", 3.175e-3, 0.01),
    ("l_bracket_m.stl", "m", "single", 1.0e-3, 0.05),
    ("u_bracket_m.stl", "m", "single", 3.0e-3, 0.1),
    ("fender_3bodies_m.stl", "m", "largest", None, None),
]


@pytest.mark.parametrize("filename, units, body, thickness, rel", REAL)
def test_real_parts_load_as_thin_solids(realparts, filename, units, body, thickness, rel):
    path = realparts / filename
    if body == "largest":
        with pytest.warns(MeshWarning, match="largest of 3 bodies"):
            loaded = load_mesh(path, units=units, body=body)
    else:
        loaded = load_quietly(path, units=units, body=body)
    info = loaded.info
    assert info["kind"] == "thin_solid" and info["skins"] == 2
    if thickness is None:
        assert 0.5e-3 < loaded.thickness < 5e-3
    else:
        assert loaded.thickness == pytest.approx(thickness, rel=rel)
    spread = info["thickness_spread"]
    assert spread[1] - spread[0] < 0.05 * loaded.thickness
    skin = loaded.mesh
    # a proper open surface: one piece, every edge on one or two faces, free edges present
    assert kept_skin_components(skin) == 1
    assert skin.is_winding_consistent and max_edge_use(skin) == 2 and info["free_edges"] > 0
    # half of the two skins (the outer skin of a bend is a little larger than the inner)
    assert skin.area == pytest.approx((info["solid_area"] - info["rim_area"]) / 2, rel=0.03)
    # the rim is a band one thickness wide along the skin's free edges
    assert info["rim_area"] == pytest.approx(info["free_edge_length"] * loaded.thickness, rel=0.1)


@pytest.mark.parametrize("filename, units, body, thickness, rel", REAL)
def test_real_parts_are_ready_to_plan(realparts, filename, units, body, thickness, rel):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshWarning)
        part = go.Part.from_file(realparts / filename, units=units, body=body)
    # every point of a sheet is near an edge: within half the sheet's width
    distance = part.edge_distance(part.face_centroids)
    assert np.all(np.isfinite(distance)) and distance.max() <= part.lengths[1] / 2
    # three clamps spread over the part hold it (Theorem 3: non-collinear clamps)
    local = (part.face_centroids - part.center_mass) @ part.frame.T
    faces = [local[:, 0].argmin(), local[:, 0].argmax(), np.abs(local[:, 1]).argmax()]
    assert go.is_force_closure(part.grasp(faces))
    assert go.sdqm(part.grasp(faces).points, part.lengths) > 0


def test_real_plate_geometry(realparts):
    part = go.Part.from_file(realparts / "tray_bottom_plate_mm.stl", units="mm")
    assert part.info["faces_read"] == 4520
    assert np.allclose(part.lengths, [0.3556, 0.3556, 3.175e-3], rtol=1e-3)
    assert np.allclose(np.abs(part.face_normals @ part.frame[2]), 1)
    assert part.mass == pytest.approx(part.area * 3.175e-3 * 7850)


def test_real_fender_refuses_several_bodies_by_default(realparts):
    with pytest.raises(ValueError, match="3 disconnected bodies"):
        go.Part.from_file(realparts / "fender_3bodies_m.stl")


def test_real_part_in_wrong_units_warns(realparts):
    with pytest.warns(MeshWarning, match="units='mm'"):
        load_mesh(realparts / "tray_bottom_plate_mm.stl", units="m", thickness=3.175)


# -- reporting ----------------------------------------------------------------------------


def test_describe_mesh_reports_what_was_detected(realparts, tmp_path):
    text = go.describe_mesh(load_quietly(realparts / "tray_bottom_plate_mm.stl", units="mm"))
    assert "thin solid" in text and "3.175 mm (estimated" in text
    assert "4520 read" in text and "0.3556 x 0.3556 x 0.003175 m" in text
    path = write_obj(tmp_path / "sheet.obj", *grid_plate())
    with pytest.warns(MeshWarning):
        part = go.Part.from_file(path, units="m")  # 300 m: implausible
    text = go.describe_mesh(part)
    assert "open surface" in text and "2 mm (default" in text and "implausible" in text


# -- hostile mesh files (issue 18): messages that name the file and the fix ---------------


def binary_stl(path, triangles, count=None):
    triangles = np.asarray(triangles, dtype="<f4").reshape(-1, 3, 3)
    body = b"".join(struct.pack("<12fH", 0, 0, 0, *t.ravel(), 0) for t in triangles)
    path.write_bytes(b"binary header".ljust(80, b" ") + struct.pack("<I", len(triangles) if count is None else count) + body)
    return path


def test_truncated_binary_stl_says_truncated(tmp_path):
    # was: "No module named 'charset_normalizer'"
    tri = [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]] * 4
    path = binary_stl(tmp_path / "cut.stl", tri)
    path.write_bytes(path.read_bytes()[:-30])
    with pytest.raises(go.GraspoptError, match=r"cut.stl: not a readable STL mesh: .*announces 4 triangles \(284 bytes\) but the file has 254 bytes \(truncated"):
        load_mesh(path)


def test_an_image_renamed_stl_says_what_it_is(tmp_path):
    path = tmp_path / "photo.stl"
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 4)
    with pytest.raises(go.GraspoptError, match="photo.stl: is a PNG image, not a STL mesh"):
        load_mesh(path)
    obj = tmp_path / "photo.obj"
    obj.write_bytes(path.read_bytes())
    with pytest.raises(go.GraspoptError, match="photo.obj: is a PNG image"):
        load_mesh(obj)


def test_binary_stl_over_the_face_cap_is_refused_before_reading(tmp_path, monkeypatch):
    tri = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]]) + np.arange(20)[:, None, None]
    path = binary_stl(tmp_path / "big.stl", tri)
    monkeypatch.setattr(trimesh, "load", lambda *a, **k: pytest.fail("read a file it should have refused"))
    with pytest.raises(go.GraspoptError, match="big.stl: 20 faces is more than the limit of 10"):
        load_mesh(path, max_faces=10)


def test_a_stray_far_vertex_is_named(tmp_path):
    # was: "every face is degenerate"
    vertices, faces = grid_plate(nx=4, ny=3)
    vertices = np.vstack([vertices, [1e30, 0, 0], [0, 1, 0]])
    faces = np.vstack([faces, [len(vertices) - 2, len(vertices) - 1, 0]])
    path = write_obj(tmp_path / "stray.obj", vertices, faces)
    with pytest.raises(go.GraspoptError, match=rf"stray.obj: vertex {len(vertices) - 2} at .* m from the origin, beyond the limit of 1e\+06 m.*stray vertex"):
        load_mesh(path, units="mm")


from fuzz import FUZZ_EXAMPLES  # noqa: E402

_VALID_OBJ = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n"


def _mutations(seed_bytes):
    return st.tuples(st.integers(0, len(seed_bytes)), st.integers(0, 40), st.binary(max_size=40)).map(
        lambda cut: seed_bytes[: cut[0]] + cut[2] + seed_bytes[cut[0] + cut[1] :]
    )


_STL_SEED = (
    b"h".ljust(80, b" ")
    + struct.pack("<I", 2)
    + struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0)
    + struct.pack("<12fH", 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0)
)
_ASCII_STL = b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid x\n"


@settings(max_examples=FUZZ_EXAMPLES, deadline=None)
@given(
    suffix=st.sampled_from(["stl", "obj"]),
    content=st.binary(max_size=400) | _mutations(_STL_SEED) | _mutations(_ASCII_STL) | _mutations(_VALID_OBJ),
)
def test_fuzz_mesh_files_raise_only_graspopt_errors(tmp_path_factory, suffix, content):
    path = tmp_path_factory.mktemp("mesh") / f"fuzz.{suffix}"
    path.write_bytes(content)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            loaded = load_mesh(path)
        except go.GraspoptError as error:
            assert "fuzz." in str(error)
            return
    assert len(loaded.mesh.faces) > 0 and np.all(np.isfinite(loaded.mesh.vertices))


def test_an_obj_vertex_with_two_coordinates_names_the_file(tmp_path):
    # found by the fuzz test: "cannot reshape array of size 8 into shape (3)"
    path = tmp_path / "short.obj"
    path.write_bytes(b"v 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(go.GraspoptError, match="short.obj: not a readable OBJ mesh"):
            load_mesh(path)
