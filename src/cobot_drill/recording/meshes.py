"""Triangle meshes of MuJoCo's primitive geoms in the geom's frame (centred, axis z, ``size``
half sizes): positions [m], outward unit normals, triangles counter-clockwise seen from outside."""

from __future__ import annotations

import dataclasses

import numpy as np

#: Segments around an axis (cylinders, capsules, spheres).
N_AROUND = 32
#: Segments from pole to pole of a sphere (even, so capsules split at the equator).
N_POLAR = 16


@dataclasses.dataclass(frozen=True, eq=False)
class TriMesh:
    """A triangle mesh: positions [m], unit outward normals, CCW triangles (vertex indices)."""

    positions: np.ndarray
    normals: np.ndarray
    triangles: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.positions)
        if self.positions.shape != (n, 3) or self.normals.shape != (n, 3):
            raise ValueError("positions and normals must both be (V, 3)")
        if self.triangles.ndim != 2 or self.triangles.shape[1] != 3:
            raise ValueError("triangles must be (T, 3)")
        if self.triangles.size and (self.triangles.min() < 0 or self.triangles.max() >= n):
            raise ValueError("triangle indices outside 0..V-1")


def _concat(*meshes: TriMesh) -> TriMesh:
    pos, nor, tri, off = [], [], [], 0
    for m in meshes:
        pos.append(m.positions)
        nor.append(m.normals)
        tri.append(m.triangles + off)
        off += len(m.positions)
    return TriMesh(np.concatenate(pos), np.concatenate(nor), np.concatenate(tri))


def _grid_triangles(rows: int, cols: int) -> np.ndarray:
    """Two triangles per cell of a ``(rows+1) × (cols+1)`` vertex grid (row-major), int32."""
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    a = r * (cols + 1) + c
    b, d = a + 1, a + cols + 1
    e = d + 1
    tri = np.concatenate([np.stack([a, d, b], -1), np.stack([b, d, e], -1)], axis=None)
    return tri.reshape(-1, 3).astype(np.int32)


def box(half: np.ndarray) -> TriMesh:
    """Box of half extents ``half`` [m] (24 vertices: 4 per face, 12 triangles)."""
    hx, hy, hz = (float(v) for v in half)
    pos, nor, tri = [], [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            v = np.cross(n, u)
            corners = [n + a * u + b * v for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
            k = len(pos)
            pos += [c * (hx, hy, hz) for c in corners]
            nor += [n] * 4
            tri += [(k, k + 1, k + 2), (k, k + 2, k + 3)]
    return TriMesh(np.array(pos), np.array(nor), np.array(tri, dtype=np.int32))


def _sphere_rows(theta: np.ndarray, n_around: int) -> np.ndarray:
    """Unit-sphere points (= normals) on rows of polar angle ``theta`` (duplicated seam)."""
    phi = np.linspace(0.0, 2 * np.pi, n_around + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)


def ellipsoid(semi_axes: np.ndarray, n_around: int = N_AROUND, n_polar: int = N_POLAR) -> TriMesh:
    """Ellipsoid of semi-axes ``(a, b, c)`` [m] (a sphere when they are equal)."""
    abc = np.asarray(semi_axes, dtype=float)
    unit = _sphere_rows(np.linspace(0.0, np.pi, n_polar + 1), n_around)
    pos = unit * abc
    nor = unit / abc
    nor /= np.linalg.norm(nor, axis=1, keepdims=True)
    # rows run from the +z pole down: (a, d, b) is CCW seen from outside.
    return TriMesh(pos, nor, _grid_triangles(n_polar, n_around))


def sphere(radius: float, n_around: int = N_AROUND, n_polar: int = N_POLAR) -> TriMesh:
    """Sphere of ``radius`` [m]."""
    return ellipsoid(np.full(3, float(radius)), n_around, n_polar)


def _disc(radius: float, z: float, up: bool, n_around: int) -> TriMesh:
    phi = np.linspace(0.0, 2 * np.pi, n_around + 1)[:-1]
    rim = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), np.full(n_around, z)])
    pos = np.vstack([[0.0, 0.0, z], rim])
    nor = np.tile([0.0, 0.0, 1.0 if up else -1.0], (n_around + 1, 1))
    i = np.arange(n_around)
    j = (i + 1) % n_around
    tri = np.column_stack([np.zeros(n_around, int), 1 + i, 1 + j])
    if not up:
        tri = tri[:, [0, 2, 1]]
    return TriMesh(pos, nor, tri.astype(np.int32))


def cylinder(radius: float, half_length: float, n_around: int = N_AROUND) -> TriMesh:
    """Closed cylinder along z, ``|z| <= half_length`` [m], of ``radius`` [m]."""
    r, h = float(radius), float(half_length)
    phi = np.linspace(0.0, 2 * np.pi, n_around + 1)
    ring = np.column_stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)])
    pos = np.vstack([ring * r + [0, 0, h], ring * r - [0, 0, h]])
    side = TriMesh(pos, np.vstack([ring, ring]), _grid_triangles(1, n_around))
    return _concat(side, _disc(r, h, True, n_around), _disc(r, -h, False, n_around))


def capsule(
    radius: float, half_length: float, n_around: int = N_AROUND, n_polar: int = N_POLAR
) -> TriMesh:
    """Capsule along z: a cylinder of half length ``half_length`` [m] with hemispherical ends."""
    r, h = float(radius), float(half_length)
    half = n_polar // 2
    theta = np.concatenate(
        [np.linspace(0.0, np.pi / 2, half + 1), np.linspace(np.pi / 2, np.pi, half + 1)]
    )
    nor = _sphere_rows(theta, n_around)
    pos = nor * r
    rows = len(theta)
    shift = np.where(np.repeat(np.arange(rows) <= half, n_around + 1), h, -h)
    pos[:, 2] += shift
    return TriMesh(pos, nor, _grid_triangles(rows - 1, n_around))


def quad(half_x: float, half_y: float) -> TriMesh:
    """A rectangle in the z = 0 plane facing +z (MuJoCo planes), half extents [m]."""
    x, y = float(half_x), float(half_y)
    pos = np.array([[-x, -y, 0.0], [x, -y, 0.0], [x, y, 0.0], [-x, y, 0.0]])
    nor = np.tile([0.0, 0.0, 1.0], (4, 1))
    return TriMesh(pos, nor, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32))
