"""Terrain loaders: DEMs and meshes, rasterised to a heightfield ``Terrain``.

The reader is chosen by suffix or folder shape (``READERS`` below):

- ``.npz``: ``heights`` (H x W, m; row = y, column = x), ``cell_size`` (m) and optionally ``origin``
  (x, y of the centre of cell (0, 0)); without it the raster is centred on the origin.
- ``.npy``: the heights only; give its cell size (``resolution_m``).
- ``.png``: a greyscale (16-bit) image, top row = largest y; height = pixel value *
  ``height_scale`` (m per count); give its cell size (``resolution_m``). Centred on the origin.
- ``.las``, ``.laz``: a LiDAR point cloud, its DTM at ``resolution_m`` (``gpnav.simulation.las``).
- ``.tif``, ``.tiff``: a GeoTIFF DEM, its own cell size and origin (``gpnav.simulation.geotiff``).
- ``.dae`` (COLLADA, parsed here with xml.etree: ``<unit meter>``, ``<up_axis>``, node
  ``<matrix>``/``<translate>``/``<rotate>``/``<scale>``, ``instance_node``), ``.obj``, ``.stl``,
  ``.ply``, ``.off`` (Open3D), a Gazebo model folder (``model.sdf`` or the newest
  ``model-*.sdf``: every link's collision meshes, with their ``<scale>`` and poses, ``model://``
  URIs resolved inside the folder) or an ``.sdf`` file.

Meshes are rasterised at ``resolution_m`` over their x-y bounding box by casting one vertical ray
down per cell (Open3D's RaycastingScene, all rays at once): the first hit is the top surface, so a
base box under a terrain is ignored. Cells no ray hits take the nearest hit's height. DEMs keep
their own cell size. Every loaded terrain's ``source`` says what it was read as: kind, surface,
units, cell size and the offset subtracted from the file's coordinates (LAS and GeoTIFF files far
from the origin are centred; ``gpnav.simulation.dtm``).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path

import numpy as np

from gpnav.errors import InputError
from gpnav.grid import GridGeometry, rotation_rpy
from gpnav.simulation.crs import Units
from gpnav.simulation.terrain import Terrain

MESH_SUFFIXES = (".dae", ".obj", ".stl", ".ply", ".off")
RASTER_RESOLUTION_M = 0.1  # the raster cell of a mesh or LiDAR cloud where none is given


def load_terrain(
    path: str | Path,
    resolution_m: float | None = None,
    height_scale: float | None = None,
    apron_m: float = 0.0,
) -> Terrain:
    """The DEM, LiDAR cloud or mesh at ``path`` as a heightfield terrain (module docstring).

    ``resolution_m`` is the raster cell of meshes and LAS/LAZ clouds (default
    ``RASTER_RESOLUTION_M``) and the cell size that .npy and .png DEMs (and a TIFF without a
    geotransform) need; ``height_scale`` the metres per count of a .png; ``apron_m`` extends the
    terrain on every side with its border heights (``Terrain.with_apron``).
    """
    if apron_m < 0:
        raise InputError(f"apron must not be negative, got {apron_m}", path)
    return _load(Path(path), resolution_m, height_scale).with_apron(apron_m)


def _load(path: Path, resolution_m: float | None, height_scale: float | None) -> Terrain:
    if not path.exists():
        raise InputError("no such file or folder", path)
    if resolution_m is not None and resolution_m <= 0:
        raise InputError(f"resolution must be positive, got {resolution_m}", path)
    raster_m = RASTER_RESOLUTION_M if resolution_m is None else resolution_m
    suffix = path.suffix.lower()
    if path.is_dir():
        terrain = rasterise(read_sdf_triangles(_find_sdf(path)), raster_m, path.name)
        kind = "Gazebo model"
    elif suffix in (".las", ".laz"):
        from gpnav.simulation.las import las_terrain

        return las_terrain(path, raster_m)
    elif suffix in (".tif", ".tiff"):
        from gpnav.simulation.geotiff import geotiff_terrain

        return geotiff_terrain(path, resolution_m)
    elif suffix in DEM_READERS:
        heights, cell, origin = DEM_READERS[suffix](path, resolution_m, height_scale)
        terrain = dem_terrain(heights, cell, origin, path)
        kind = f"{suffix[1:]} DEM"
    elif suffix in MESH_READERS:
        terrain = rasterise(MESH_READERS[suffix](path), raster_m, path.stem)
        kind = f"{suffix[1:]} mesh"
    else:
        known = ", ".join([*DEM_READERS, ".las", ".laz", ".tif", *MESH_READERS, "a model folder"])
        raise InputError(f"unknown terrain format {suffix or '(none)'!r} (known: {known})", path)
    terrain.source = {
        "kind": kind,
        "units": Units(source="metres, as the format defines").describe(),
        "cell_size_m": terrain.geometry.resolution_m,
        "offset_m": [0.0, 0.0],
    }
    return terrain


def is_terrain_path(path: str | Path) -> bool:
    """Whether ``path`` is a terrain rather than a scan input: a terrain suffix, an .npz with a
    ``heights`` array, a Gazebo model folder or an .sdf file."""
    import zipfile

    path = Path(path)
    suffix = path.suffix.lower()
    if path.is_dir():
        return any((path / n).is_file() for n in ("model.sdf", "model.config")) or any(
            path.glob("model-*.sdf")
        )
    if suffix == ".npz":
        try:
            with zipfile.ZipFile(path) as archive:
                return "heights.npy" in archive.namelist()
        except (OSError, zipfile.BadZipFile):
            return False
    return suffix in (".las", ".laz", ".tif", ".tiff", *DEM_READERS, *MESH_READERS)


# ---------------------------------------------------------------------------------------------
# DEMs


def dem_terrain(
    heights: np.ndarray, cell_size_m: float, origin: np.ndarray | None, path: Path
) -> Terrain:
    """Check a DEM raster and wrap it as a terrain (centred on the origin without ``origin``)."""
    heights = np.asarray(heights, dtype=np.float64)
    if heights.ndim != 2 or min(heights.shape) < 2:
        raise InputError(
            f"heights must be a 2-D raster of at least 2 x 2, got {heights.shape}", path
        )
    if not np.isfinite(heights).all():
        raise InputError("heights contain NaN or infinite values", path)
    if not (np.isfinite(cell_size_m) and cell_size_m > 0):
        raise InputError(f"cell size must be positive, got {cell_size_m}", path)
    h, w = heights.shape
    if origin is None:
        origin = (-(w - 1) / 2 * cell_size_m, -(h - 1) / 2 * cell_size_m)
    geometry = GridGeometry((h, w), (float(origin[0]), float(origin[1])), float(cell_size_m))
    return Terrain(heights, geometry, path.stem)


def _need(value: float | None, what: str, path: Path) -> float:
    if value is None:
        raise InputError(f"a {path.suffix} terrain needs {what}", path)
    return float(value)


def _read_npz(path: Path, cell_size_m: float | None, height_scale: float | None):
    try:
        with np.load(path) as data:
            arrays = {k: data[k] for k in data.files}
    except Exception as exc:  # zipfile, pickle and OS errors alike
        raise InputError(f"cannot read: {exc}", path) from exc
    if "heights" not in arrays:
        raise InputError(f"no 'heights' array (found: {', '.join(arrays) or 'none'})", path)
    cell = arrays.get("cell_size")
    cell = float(np.asarray(cell).ravel()[0]) if cell is not None else cell_size_m
    origin = arrays.get("origin")
    return (
        arrays["heights"],
        _need(cell, "a 'cell_size' array or a cell size (--terrain-resolution)", path),
        origin,
    )


def _read_npy(path: Path, cell_size_m: float | None, height_scale: float | None):
    try:
        heights = np.load(path, allow_pickle=False)
    except Exception as exc:
        raise InputError(f"cannot read: {exc}", path) from exc
    return heights, _need(cell_size_m, "its cell size (--terrain-resolution)", path), None


def _read_png(path: Path, cell_size_m: float | None, height_scale: float | None):
    from PIL import Image, UnidentifiedImageError

    cell = _need(cell_size_m, "its cell size (--terrain-resolution)", path)
    scale = _need(height_scale, "its height scale in m per count (--height-scale)", path)
    try:
        with Image.open(path) as image:
            pixels = np.array(image)
    except (OSError, UnidentifiedImageError) as exc:
        raise InputError(f"cannot read: {exc}", path) from exc
    if pixels.ndim != 2 or not np.issubdtype(pixels.dtype, np.integer):
        raise InputError(f"not a greyscale image (array {pixels.shape}, {pixels.dtype})", path)
    return np.flipud(pixels).astype(np.float64) * scale, cell, None


DEM_READERS: dict[str, Callable] = {".npz": _read_npz, ".npy": _read_npy, ".png": _read_png}


# ---------------------------------------------------------------------------------------------
# Meshes: every reader returns triangles (T x 3 x 3, m) in the terrain frame.


def _read_open3d(path: Path) -> np.ndarray:
    import open3d as o3d

    with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
        mesh = o3d.io.read_triangle_mesh(str(path))
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    triangles = np.asarray(mesh.triangles, dtype=np.int64)
    if len(triangles) == 0:
        raise InputError("unreadable or holds no triangles", path)
    return vertices[triangles]


def _ns(root: ET.Element) -> str:
    return root.tag[: root.tag.index("}") + 1] if root.tag.startswith("{") else ""


def _floats(text: str | None) -> np.ndarray:
    return np.array((text or "").split(), dtype=np.float64)


def _node_transform(node: ET.Element, ns: str) -> np.ndarray:
    """The 4 x 4 transform of a COLLADA node: its transform elements composed in order."""
    m = np.eye(4)
    for child in node:
        tag = child.tag[len(ns) :]
        v = _floats(child.text)
        t = np.eye(4)
        if tag == "matrix":
            t = v.reshape(4, 4)
        elif tag == "translate":
            t[:3, 3] = v
        elif tag == "scale":
            t[:3, :3] = np.diag(v)
        elif tag == "rotate":
            from scipy.spatial.transform import Rotation

            axis = v[:3] / np.linalg.norm(v[:3])
            t[:3, :3] = Rotation.from_rotvec(axis * np.deg2rad(v[3])).as_matrix()
        else:
            continue
        m = m @ t
    return m


def _fan(vcount: np.ndarray) -> np.ndarray:
    """Corner indices (T x 3) of fan triangles of polygons with ``vcount`` corners, in order."""
    vcount = vcount.astype(np.int64)
    starts = np.concatenate([[0], np.cumsum(vcount)[:-1]])
    n_tri = np.maximum(vcount - 2, 0)
    first = np.repeat(starts, n_tri)
    k = np.arange(n_tri.sum()) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)
    return np.stack([first, first + k + 1, first + k + 2], axis=-1)


def _mesh_triangles(geometry: ET.Element, ns: str, path: Path) -> np.ndarray:
    """Triangles (T x 3 x 3) of a COLLADA <geometry>'s <mesh> in its own coordinates."""
    mesh = geometry.find(f"{ns}mesh")
    if mesh is None:
        return np.zeros((0, 3, 3))
    sources = {}
    for src in mesh.findall(f"{ns}source"):
        arr = _floats(src.findtext(f"{ns}float_array"))
        acc = src.find(f"{ns}technique_common/{ns}accessor")
        stride = int(acc.get("stride", "3")) if acc is not None else 3
        sources[src.get("id")] = arr[: len(arr) // stride * stride].reshape(-1, stride)[:, :3]
    positions = {}
    for verts in mesh.findall(f"{ns}vertices"):
        for inp in verts.findall(f"{ns}input"):
            if inp.get("semantic") == "POSITION":
                positions[verts.get("id")] = sources[inp.get("source", "").lstrip("#")]
    out = []
    for prim in mesh:
        kind = prim.tag[len(ns) :]
        if kind not in ("triangles", "polylist", "polygons"):
            continue
        inputs = prim.findall(f"{ns}input")
        stride = max(int(i.get("offset", "0")) for i in inputs) + 1
        vin = next((i for i in inputs if i.get("semantic") == "VERTEX"), None)
        if vin is None:
            continue
        points = positions.get(vin.get("source", "").lstrip("#"))
        if points is None:
            raise InputError(f"geometry {geometry.get('id')!r}: missing vertex positions", path)
        offset = int(vin.get("offset", "0"))
        if kind == "polygons":
            polys = [_floats(p.text).astype(np.int64) for p in prim.findall(f"{ns}p")]
            vcount = np.array([len(p) // stride for p in polys])
            idx = np.concatenate(polys) if polys else np.zeros(0, np.int64)
        else:
            idx = _floats(prim.findtext(f"{ns}p")).astype(np.int64)
            n = len(idx) // stride
            vcount = (
                _floats(prim.findtext(f"{ns}vcount")).astype(np.int64)
                if kind == "polylist"
                else np.full(n // 3, 3)
            )
        corners = idx.reshape(-1, stride)[:, offset]
        out.append(points[corners[_fan(vcount)]])
    return np.concatenate(out) if out else np.zeros((0, 3, 3))


def read_collada_triangles(path: Path) -> np.ndarray:
    """Triangles (T x 3 x 3, m, z up) of a COLLADA file's visual scene, units and nodes applied."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise InputError(f"cannot read COLLADA: {exc}", path) from exc
    ns = _ns(root)
    unit = root.find(f"{ns}asset/{ns}unit")
    meter = float(unit.get("meter", "1")) if unit is not None else 1.0
    up = (root.findtext(f"{ns}asset/{ns}up_axis") or "Z_UP").strip()
    to_z_up = {
        "Z_UP": np.eye(4),
        "Y_UP": np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1.0]]),
    }
    if up not in to_z_up:
        raise InputError(f"unsupported up_axis {up!r}", path)
    geometries = {g.get("id"): g for g in root.iter(f"{ns}geometry")}
    library_nodes = {n.get("id"): n for lib in root.iter(f"{ns}library_nodes") for n in lib}
    scene_ref = root.find(f"{ns}scene/{ns}instance_visual_scene")
    scenes = {s.get("id"): s for s in root.iter(f"{ns}visual_scene")}
    if not scenes:
        raise InputError("no visual_scene", path)
    scene = scenes.get(scene_ref.get("url", "").lstrip("#")) if scene_ref is not None else None
    scene = scene if scene is not None else next(iter(scenes.values()))
    cache: dict[str, np.ndarray] = {}
    out: list[np.ndarray] = []

    def visit(node: ET.Element, parent: np.ndarray, depth: int) -> None:
        if depth > 64:
            raise InputError("node hierarchy too deep (a cycle?)", path)
        m = parent @ _node_transform(node, ns)
        for inst in node.findall(f"{ns}instance_geometry"):
            gid = inst.get("url", "").lstrip("#")
            if gid not in geometries:
                raise InputError(f"instance of unknown geometry {gid!r}", path)
            if gid not in cache:
                cache[gid] = _mesh_triangles(geometries[gid], ns, path)
            tri = cache[gid]
            out.append(tri @ m[:3, :3].T + m[:3, 3])
        for inst in node.findall(f"{ns}instance_node"):
            ref = library_nodes.get(inst.get("url", "").lstrip("#"))
            if ref is not None:
                visit(ref, m, depth + 1)
        for child in node.findall(f"{ns}node"):
            visit(child, m, depth + 1)

    top = to_z_up[up] @ np.diag([meter, meter, meter, 1.0])
    for node in scene.findall(f"{ns}node"):
        visit(node, top, 0)
    triangles = np.concatenate(out) if out else np.zeros((0, 3, 3))
    if len(triangles) == 0:
        raise InputError("holds no triangles", path)
    return triangles


MESH_READERS: dict[str, Callable[[Path], np.ndarray]] = {
    ".dae": read_collada_triangles,
    ".obj": _read_open3d,
    ".stl": _read_open3d,
    ".ply": _read_open3d,
    ".off": _read_open3d,
}


# ---------------------------------------------------------------------------------------------
# Gazebo model folders


def _find_sdf(folder: Path) -> Path:
    """The model's SDF: the one model.config names, else model.sdf, else the newest model-*.sdf."""
    config = folder / "model.config"
    if config.is_file():
        try:
            names = [e.text.strip() for e in ET.parse(config).getroot().iter("sdf") if e.text]
        except ET.ParseError as exc:
            raise InputError(f"cannot read: {exc}", config) from exc
        for name in names:
            if (folder / name).is_file():
                return folder / name
    if (folder / "model.sdf").is_file():
        return folder / "model.sdf"

    def version(p: Path) -> tuple[int, ...]:
        return tuple(int(v) for v in re.findall(r"\d+", p.stem))

    candidates = sorted(folder.glob("model-*.sdf"), key=version)
    if not candidates:
        raise InputError("not a Gazebo model folder (no model.sdf or model-*.sdf)", folder)
    return candidates[-1]


def _pose(element: ET.Element | None) -> np.ndarray:
    """4 x 4 transform of an SDF <pose> (x y z roll pitch yaw); identity when absent."""
    m = np.eye(4)
    if element is None:
        return m
    v = _floats(element.findtext("pose"))
    if len(v) == 6:
        m[:3, :3] = rotation_rpy(*v[3:])
        m[:3, 3] = v[:3]
    return m


def _resolve_uri(uri: str, sdf: Path) -> Path:
    folder = sdf.parent
    if uri.startswith("model://"):
        name, _, rest = uri[len("model://") :].partition("/")
        for candidate in (folder / rest, folder.parent / name / rest):
            if candidate.is_file():
                return candidate
        raise InputError(f"cannot resolve mesh URI {uri!r} inside the model folder", sdf)
    path = Path(uri[len("file://") :] if uri.startswith("file://") else uri)
    path = path if path.is_absolute() else folder / path
    if not path.is_file():
        raise InputError(f"mesh {uri!r} not found", sdf)
    return path


def read_sdf_triangles(sdf: Path) -> np.ndarray:
    """Triangles (T x 3 x 3, m) of every link's collision meshes (visual ones if none collide)."""
    try:
        root = ET.parse(sdf).getroot()
    except (ET.ParseError, OSError) as exc:
        raise InputError(f"cannot read SDF: {exc}", sdf) from exc
    out = []
    for model in root.iter("model"):
        m_model = _pose(model)
        for link in model.findall("link"):
            m_link = m_model @ _pose(link)
            parts = link.findall("collision") or link.findall("visual")
            for part in parts:
                mesh = part.find("geometry/mesh")
                if mesh is None or not mesh.findtext("uri"):
                    continue
                mesh_path = _resolve_uri(mesh.findtext("uri").strip(), sdf)
                reader = MESH_READERS.get(mesh_path.suffix.lower())
                if reader is None or reader is read_sdf_triangles:
                    raise InputError(f"unsupported mesh format {mesh_path.suffix!r}", mesh_path)
                scale = _floats(mesh.findtext("scale")) if mesh.findtext("scale") else np.ones(3)
                m = m_link @ _pose(part)
                out.append((reader(mesh_path) * scale) @ m[:3, :3].T + m[:3, 3])
    if not out:
        raise InputError("no mesh geometry in any link", sdf)
    return np.concatenate(out)


MESH_READERS[".sdf"] = read_sdf_triangles


# ---------------------------------------------------------------------------------------------
# Rasterisation


def rasterise(triangles: np.ndarray, resolution_m: float, name: str = "mesh") -> Terrain:
    """The top surface of ``triangles`` (T x 3 x 3, m), every ``resolution_m`` over its x-y box.

    One vertical ray per cell centre, cast down from above the mesh; cells missed by every ray
    (holes) take the height of the nearest hit.
    """
    import open3d as o3d
    from scipy import ndimage

    lo = triangles.reshape(-1, 3).min(axis=0)
    hi = triangles.reshape(-1, 3).max(axis=0)
    shape = (
        int(np.floor((hi[1] - lo[1]) / resolution_m + 1e-6)) + 1,
        int(np.floor((hi[0] - lo[0]) / resolution_m + 1e-6)) + 1,
    )
    origin = np.round(lo[:2], 6)  # micrometres: drops float noise of the mesh's units
    geometry = GridGeometry(shape, (float(origin[0]), float(origin[1])), resolution_m)
    xs, ys = geometry.cell_centres()
    eps = 1e-4 * resolution_m  # keeps the border rays on the mesh
    xs = np.clip(xs, lo[0] + eps, hi[0] - eps)
    ys = np.clip(ys, lo[1] + eps, hi[1] - eps)
    top = hi[2] + 1.0
    scene = o3d.t.geometry.RaycastingScene()
    vertices = o3d.core.Tensor(triangles.reshape(-1, 3).astype(np.float32))
    faces = o3d.core.Tensor(np.arange(3 * len(triangles), dtype=np.uint32).reshape(-1, 3))
    scene.add_triangles(vertices, faces)
    rays = np.stack(
        [
            xs.ravel(),
            ys.ravel(),
            np.full(xs.size, top),
            np.zeros(xs.size),
            np.zeros(xs.size),
            -np.ones(xs.size),
        ],
        axis=-1,
    ).astype(np.float32)
    t_hit = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().reshape(shape)
    hit = np.isfinite(t_hit)
    if not hit.any():
        raise InputError(f"mesh {name!r}: no surface under any cell (degenerate triangles?)")
    heights = top - t_hit.astype(np.float64)
    if not hit.all():
        _, (r, c) = ndimage.distance_transform_edt(~hit, return_indices=True)
        heights = heights[r, c]
    return Terrain(heights, geometry, name)
