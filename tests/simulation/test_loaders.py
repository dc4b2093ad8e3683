"""Terrain loaders: DEM round trips, meshes through Open3D and COLLADA, Gazebo model folders."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import open3d as o3d
import pytest
from PIL import Image

from gpnav.errors import InputError
from gpnav.simulation.loaders import load_terrain


def surface(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return 0.4 * np.sin(0.8 * x) * np.cos(0.6 * y) + 0.05 * x + 1.0


def grid_mesh(spacing_m: float = 0.5, nx: int = 9, ny: int = 7) -> o3d.geometry.TriangleMesh:
    """``surface`` on an nx x ny vertex grid from (0, 0), two triangles a square."""
    xs, ys = np.meshgrid(np.arange(nx) * spacing_m, np.arange(ny) * spacing_m)
    vertices = np.stack([xs.ravel(), ys.ravel(), surface(xs, ys).ravel()], axis=-1)
    i = np.arange(nx * ny).reshape(ny, nx)[:-1, :-1].ravel()
    tri = np.concatenate(
        [np.stack([i, i + 1, i + nx + 1], -1), np.stack([i, i + nx + 1, i + nx], -1)]
    )
    mesh = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(vertices), o3d.utility.Vector3iVector(tri)
    )
    mesh.compute_triangle_normals()
    mesh.compute_vertex_normals()
    return mesh


def vertex_grid(spacing_m: float = 0.5, nx: int = 9, ny: int = 7):
    return np.meshgrid(np.arange(nx) * spacing_m, np.arange(ny) * spacing_m)


def test_npz_round_trip(tmp_path: Path) -> None:
    heights = np.random.default_rng(0).normal(size=(30, 40))
    np.savez(tmp_path / "dem.npz", heights=heights, cell_size=0.25, origin=np.array([3.0, -2.0]))
    t = load_terrain(tmp_path / "dem.npz")
    assert np.array_equal(t.heights, heights)
    assert t.geometry.resolution_m == 0.25 and t.geometry.origin_xy == (3.0, -2.0)
    assert t.height(np.array(3.0 + 0.25 * 5), np.array(-2.0 + 0.25 * 7)) == pytest.approx(
        heights[7, 5]
    )
    np.savez(tmp_path / "centred.npz", heights=heights, cell_size=0.5)
    xmin, xmax, ymin, ymax = load_terrain(tmp_path / "centred.npz").bounds_xy
    assert (xmin, xmax, ymin, ymax) == pytest.approx((-9.75, 9.75, -7.25, 7.25))


def test_npy_needs_its_cell_size(tmp_path: Path) -> None:
    heights = np.linspace(0, 1, 12).reshape(3, 4)
    np.save(tmp_path / "dem.npy", heights)
    t = load_terrain(tmp_path / "dem.npy", resolution_m=2.0)
    assert np.array_equal(t.heights, heights) and t.geometry.resolution_m == 2.0
    with pytest.raises(
        InputError, match=r"dem\.npy: a \.npy terrain needs its cell size \(--terrain-resolution\)"
    ):
        load_terrain(tmp_path / "dem.npy")


def test_png16_round_trip(tmp_path: Path) -> None:
    counts = np.random.default_rng(1).integers(0, 65535, size=(20, 25)).astype(np.uint16)
    Image.fromarray(counts).save(tmp_path / "dem.png")  # top row of the image = largest y
    t = load_terrain(tmp_path / "dem.png", resolution_m=0.2, height_scale=1e-4)
    assert t.heights == pytest.approx(np.flipud(counts) * 1e-4, abs=1e-12)
    assert t.heights[-1, 0] == pytest.approx(counts[0, 0] * 1e-4)
    with pytest.raises(InputError, match="height scale"):
        load_terrain(tmp_path / "dem.png", resolution_m=0.2)


@pytest.mark.parametrize("suffix", [".obj", ".stl"])
def test_open3d_mesh_loads_with_its_heights(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"terrain{suffix}"
    assert o3d.io.write_triangle_mesh(str(path), grid_mesh())
    t = load_terrain(path, resolution_m=0.1)
    assert t.geometry.shape == (31, 41) and t.geometry.origin_xy == (0.0, 0.0)
    xs, ys = vertex_grid()
    assert t.height(xs, ys) == pytest.approx(surface(xs, ys), abs=1e-5)
    # Between vertices the raster follows the triangles' planes: within the chord error.
    fx, fy = t.geometry.cell_centres()
    assert np.abs(t.heights - surface(fx, fy)).max() < 0.05


def test_top_surface_over_a_base_box(tmp_path: Path) -> None:
    mesh = grid_mesh()
    box = o3d.geometry.TriangleMesh.create_box(4.0, 3.0, 0.5)  # under the surface (z >= 0.55)
    box.compute_triangle_normals()
    path = tmp_path / "with_base.stl"
    o3d.io.write_triangle_mesh(str(path), mesh + box)
    xs, ys = vertex_grid()
    assert load_terrain(path).height(xs, ys) == pytest.approx(surface(xs, ys), abs=1e-5)


COLLADA = """<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit meter="0.0254" name="inch"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries><geometry id="g"><mesh>
    <source id="pos"><float_array id="pa" count="{n}">{positions}</float_array>
      <technique_common><accessor source="#pa" count="{nv}" stride="3"/></technique_common>
    </source>
    <vertices id="v"><input semantic="POSITION" source="#pos"/></vertices>
    <polylist count="{nq}"><input semantic="VERTEX" source="#v" offset="0"/>
      <vcount>{vcount}</vcount><p>{quads}</p></polylist>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node name="root">
    <node name="group"><matrix>1 0 0 -100 0 1 0 50 0 0 1 10 0 0 0 1</matrix>
      <instance_geometry url="#g"/></node>
  </node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"""


def write_collada(path: Path) -> None:
    """``surface`` in inches as quads (a polylist), offset by a node matrix (in inches too)."""
    xs, ys = vertex_grid()
    inch = 0.0254
    positions = np.stack([xs.ravel(), ys.ravel(), surface(xs, ys).ravel()], -1) / inch
    positions[:, :2] -= [-100, 50]  # the node matrix puts them back
    positions[:, 2] -= 10
    i = np.arange(63).reshape(7, 9)[:-1, :-1].ravel()
    quads = np.stack([i, i + 1, i + 10, i + 9], -1)
    path.write_text(
        COLLADA.format(
            n=positions.size,
            nv=len(positions),
            positions=" ".join(f"{v:.9f}" for v in positions.ravel()),
            nq=len(quads),
            vcount=" ".join(["4"] * len(quads)),
            quads=" ".join(map(str, quads.ravel())),
        )
    )


def test_collada_units_and_node_transforms(tmp_path: Path) -> None:
    write_collada(tmp_path / "t.dae")
    t = load_terrain(tmp_path / "t.dae", resolution_m=0.1)
    assert t.geometry.origin_xy == pytest.approx((0.0, 0.0), abs=1e-6)
    xs, ys = vertex_grid()
    assert t.height(xs, ys) == pytest.approx(surface(xs, ys), abs=1e-5)


def test_gazebo_model_folder_applies_its_scale(tmp_path: Path) -> None:
    model = tmp_path / "hills"
    (model / "meshes").mkdir(parents=True)
    write_collada(model / "meshes" / "hills.dae")
    (model / "model.sdf").write_text(
        '<?xml version="1.0"?><sdf version="1.6"><model name="hills"><static>true</static>'
        "<link name='link'><collision name='c'><geometry><mesh>"
        "<uri>model://hills/meshes/hills.dae</uri><scale>1 1 0.5</scale>"
        "</mesh></geometry></collision></link></model></sdf>"
    )
    t = load_terrain(model, resolution_m=0.1)
    xs, ys = vertex_grid()
    assert t.height(xs, ys) == pytest.approx(0.5 * surface(xs, ys), abs=1e-5)


def test_errors_name_the_file_and_the_problem(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="missing.obj: no such file"):
        load_terrain(tmp_path / "missing.obj")
    (tmp_path / "t.xyz").write_text("1 2 3")
    with pytest.raises(InputError, match=r"t\.xyz: unknown terrain format '\.xyz'"):
        load_terrain(tmp_path / "t.xyz")
    (tmp_path / "bad.dae").write_text("<COLLADA><unclosed>")
    with pytest.raises(InputError, match="bad.dae: cannot read COLLADA"):
        load_terrain(tmp_path / "bad.dae")
    (tmp_path / "empty.obj").write_text("# nothing\n")
    with pytest.raises(InputError, match="empty.obj: unreadable or holds no triangles"):
        load_terrain(tmp_path / "empty.obj")
    np.savez(tmp_path / "nh.npz", z=np.zeros((3, 3)))
    with pytest.raises(InputError, match="nh.npz: no 'heights' array"):
        load_terrain(tmp_path / "nh.npz")
    (tmp_path / "garbage.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="garbage.npz: cannot read"):
        load_terrain(tmp_path / "garbage.npz")
    (tmp_path / "folder").mkdir()
    with pytest.raises(InputError, match="folder: not a Gazebo model folder"):
        load_terrain(tmp_path / "folder")


def test_real_environment_a_loads_with_the_mesh_heights(env_a_dir: Path) -> None:
    t = load_terrain(env_a_dir)  # the model folder: SDF scale (1, 1, 0.5), COLLADA in inches
    assert t.geometry.shape == (201, 201)
    assert t.bounds_xy == pytest.approx((-10.0, 10.0, -10.0, 10.0), abs=1e-5)
    assert t.heights.min() == pytest.approx(0.0, abs=1e-6)
    assert 2.0 < t.heights.max() < 2.2
    # The mesh's own vertices, read independently: the largest geometry, moved by its node.
    root = ET.parse(env_a_dir / "meshes" / "env_a.dae").getroot()
    ns = "{http://www.collada.org/2005/11/COLLADASchema}"
    sources = {s.get("id"): s for s in root.iter(f"{ns}source")}
    position_ids = [
        i.get("source").lstrip("#")
        for i in root.iter(f"{ns}input")
        if i.get("semantic") == "POSITION"
    ]
    positions = max((sources[i] for i in position_ids), key=lambda s: len(s[0].text))
    v = np.array(positions[0].text.split(), float).reshape(-1, 3)
    offset = np.array(root.find(f".//{ns}node[@name='group_0']/{ns}matrix").text.split(), float)
    v = v + offset.reshape(4, 4)[:3, 3]
    x, y, z = v[:, 0] * 0.0254, v[:, 1] * 0.0254, v[:, 2] * 0.0254 * 0.5
    assert len(np.unique(np.round(v[:, :2] / 7.874016).astype(int), axis=0)) == 101 * 101
    assert t.height(x, y) == pytest.approx(z, abs=1e-3)


def test_an_apron_extends_a_terrain_with_its_border_heights(tmp_path) -> None:
    heights = np.arange(12.0).reshape(3, 4)
    np.savez(tmp_path / "dem.npz", heights=heights, cell_size=0.5)
    plain = load_terrain(tmp_path / "dem.npz")
    wide = load_terrain(tmp_path / "dem.npz", apron_m=1.0)
    assert wide.heights.shape == (7, 8)
    xmin, xmax, ymin, ymax = plain.bounds_xy
    assert wide.bounds_xy == pytest.approx((xmin - 1.0, xmax + 1.0, ymin - 1.0, ymax + 1.0))
    np.testing.assert_array_equal(wide.heights[2:5, 2:6], heights)
    assert wide.height(xmin - 0.8, ymin - 0.8) == pytest.approx(heights[0, 0])
    assert wide.height(xmax + 0.8, ymax) == pytest.approx(heights[-1, -1])
