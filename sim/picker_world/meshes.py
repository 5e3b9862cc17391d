"""Triangle meshes written as OBJ files for PyBullet (pure numpy, no PyBullet import).

Static scenery is merged into a few meshes (one per colour) because both renderers pay per draw call:
measured on 2 CPU cores, a greenhouse with one body per leaf rendered 2-3x slower than the merged scene.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

Triangles = tuple[NDArray[np.float64], NDArray[np.float64]]  # (vertices (3N, 3), normals (3N, 3))


def _transform(
    v: NDArray[np.float64], n: NDArray[np.float64], world_T_local: NDArray[np.float64]
) -> Triangles:
    r, t = world_T_local[:3, :3], world_T_local[:3, 3]
    return v @ r.T + t, n @ r.T


def box_triangles(size: tuple[float, float, float], world_T_local: NDArray[np.float64]) -> Triangles:
    """12 flat-shaded triangles of a box with full extents `size` (m) centred at the local origin."""
    hx, hy, hz = (s / 2.0 for s in size)
    verts, norms = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            nrm = np.zeros(3)
            nrm[axis] = sign
            u, w = (axis + 1) % 3, (axis + 2) % 3
            if sign < 0:
                u, w = w, u  # counter-clockwise seen from outside
            half = np.array([hx, hy, hz])
            c = nrm * half
            du = np.zeros(3)
            du[u] = half[u]
            dw = np.zeros(3)
            dw[w] = half[w]
            quad = [c - du - dw, c + du - dw, c + du + dw, c - du + dw]
            for tri in ((0, 1, 2), (0, 2, 3)):
                for k in tri:
                    verts.append(quad[k])
                    norms.append(nrm)
    return _transform(np.array(verts), np.array(norms), world_T_local)


def cylinder_triangles(
    radius: float, length: float, world_T_local: NDArray[np.float64], segments: int = 10
) -> Triangles:
    """Side and caps of a cylinder along local z, centred at the local origin."""
    verts, norms = [], []
    h = length / 2.0
    for i in range(segments):
        a0, a1 = 2 * math.pi * i / segments, 2 * math.pi * (i + 1) / segments
        p0 = np.array([math.cos(a0), math.sin(a0), 0.0])
        p1 = np.array([math.cos(a1), math.sin(a1), 0.0])
        b0, b1 = radius * p0 - [0, 0, h], radius * p1 - [0, 0, h]
        t0, t1 = radius * p0 + [0, 0, h], radius * p1 + [0, 0, h]
        for v, n in ((b0, p0), (b1, p1), (t1, p1), (b0, p0), (t1, p1), (t0, p0)):
            verts.append(v)
            norms.append(n)
        top, bot = np.array([0, 0, h]), np.array([0, 0, -h])
        for v in (top, t0, t1):
            verts.append(v)
            norms.append(np.array([0.0, 0.0, 1.0]))
        for v in (bot, b1, b0):
            verts.append(v)
            norms.append(np.array([0.0, 0.0, -1.0]))
    return _transform(np.array(verts, dtype=float), np.array(norms, dtype=float), world_T_local)


def write_obj(path: Path, parts: list[Triangles]) -> None:
    """Write triangle soups as one OBJ (vertex/normal per corner, no sharing)."""
    v = np.concatenate([p[0] for p in parts])
    n = np.concatenate([p[1] for p in parts])
    lines = ["o merged"]
    lines += [f"v {a:.5f} {b:.5f} {c:.5f}" for a, b, c in v]
    lines += [f"vn {a:.4f} {b:.4f} {c:.4f}" for a, b, c in n]
    lines += [f"f {i + 1}//{i + 1} {i + 2}//{i + 2} {i + 3}//{i + 3}" for i in range(0, len(v), 3)]
    path.write_text("\n".join(lines) + "\n")


def write_spheroid(
    path: Path, semi_axes: tuple[float, float, float], n_lat: int = 14, n_lon: int = 24
) -> None:
    """UV spheroid with semi-axes (a, b, c) m baked into the vertices and exact ellipsoid normals.

    Baked rather than scaled with meshScale: the EGL plugin caches a mesh by file name and ignores the
    meshScale of later shapes made from the same file (measured), so every size needs its own file.
    """
    a, b, c = semi_axes
    verts, norms = [], []
    for i in range(n_lat + 1):
        th = math.pi * i / n_lat
        for j in range(n_lon):
            ph = 2 * math.pi * j / n_lon
            x, y, z = math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)
            verts.append((a * x, b * y, c * z))
            nx, ny, nz = x / a, y / b, z / c
            nn = math.sqrt(nx * nx + ny * ny + nz * nz)
            norms.append((nx / nn, ny / nn, nz / nn))
    faces = []
    for i in range(n_lat):
        for j in range(n_lon):
            p0, p1 = i * n_lon + j, i * n_lon + (j + 1) % n_lon
            p2, p3 = p0 + n_lon, p1 + n_lon
            # Counter-clockwise seen from outside (EGL culls back faces).
            if i > 0:
                faces.append((p0, p3, p1))
            if i < n_lat - 1:
                faces.append((p0, p2, p3))
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in verts]
    lines += [f"vn {x:.6f} {y:.6f} {z:.6f}" for x, y, z in norms]
    lines += [f"f {i + 1}//{i + 1} {j + 1}//{j + 1} {k + 1}//{k + 1}" for i, j, k in faces]
    path.write_text("\n".join(lines) + "\n")


def _outline_fan(
    cx: float, cy: float, length: float, width: float, angle: float, n: int = 10
) -> list[NDArray[np.float64]]:
    """Triangles (3 corners each, z = 0 plane) of an ovate leaf blade: pointed tip at +x, rounded base."""
    pts = []
    for k in range(n + 1):
        t = k / n
        half = 0.5 * width * math.sin(math.pi * t) ** 0.8 * (1.15 - 0.3 * t)
        pts.append((t - 0.5) * length)
        pts.append(half)
    outline = np.array(pts).reshape(-1, 2)
    top = outline
    bottom = outline[::-1] * np.array([1.0, -1.0])
    ring = np.concatenate([top, bottom[1:-1]])
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    ring = ring @ rot.T + np.array([cx, cy])
    centre = np.array([cx, cy])
    tris = []
    for i in range(len(ring)):
        a, b = ring[i], ring[(i + 1) % len(ring)]
        # The midrib stands a little above the margin: a folded blade shades unevenly.
        tris.append(np.array([[centre[0], centre[1], 0.15 * width * 0.1], [a[0], a[1], 0.0], [b[0], b[1], 0.0]]))
    return tris


def leaf_triangles(
    kind: str, size: tuple[float, float, float], world_T_local: NDArray[np.float64]
) -> tuple[Triangles, Triangles]:
    """(upper side, lower side) triangles of a leaf of length size[0] (local x) and width size[1] (local y):
    leaf_tomato = a compound leaf (terminal leaflet and two pairs on a rachis), leaf_citrus = one ovate
    blade. Both sides are meshed (back faces are culled), each with its own normal."""
    length, width = size[0], size[1]
    if kind == "leaf_citrus":
        tris = _outline_fan(0.0, 0.0, length, width, 0.0, 6)
    else:
        # Terminal leaflet and one pair: the outline of a compound leaf at a few triangles per leaflet
        # (the rasteriser's cost follows the vertex count: tens of leaves per plant).
        ll = 0.45 * length
        lw = 0.6 * width
        tris = _outline_fan(length / 2 - ll / 2, 0.0, ll, lw, 0.0, 5)
        for side in (1.0, -1.0):
            tris += _outline_fan(math.cos(1.0) * ll / 2, side * math.sin(1.0) * ll / 2, ll, lw, side * 1.0, 5)
        tris.append(np.array([[-length / 2, -0.002, 0.0], [length / 2 - ll, 0.0, 0.0], [-length / 2, 0.002, 0.0]]))
    up_v, up_n, lo_v, lo_n = [], [], [], []
    for t in tris:
        nrm = np.cross(t[1] - t[0], t[2] - t[0])
        nn = float(np.linalg.norm(nrm))
        nrm = nrm / nn if nn > 0 else np.array([0.0, 0.0, 1.0])
        if nrm[2] < 0:
            t = t[[0, 2, 1]]
            nrm = -nrm
        up_v += list(t)
        up_n += [nrm] * 3
        lo_v += list(t[[0, 2, 1]])
        lo_n += [-nrm] * 3
    up = _transform(np.array(up_v), np.array(up_n), world_T_local)
    lo = _transform(np.array(lo_v), np.array(lo_n), world_T_local)
    return up, lo


def sphere_triangles(diameter: float, world_T_local: NDArray[np.float64], n_lat: int = 6, n_lon: int = 10) -> Triangles:
    """A coarse UV sphere (background fruit)."""
    r = diameter / 2.0
    verts, norms = [], []

    def pt(i: int, j: int) -> NDArray[np.float64]:
        th, ph = math.pi * i / n_lat, 2 * math.pi * j / n_lon
        return np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)])

    for i in range(n_lat):
        for j in range(n_lon):
            a, b, c, d = pt(i, j), pt(i + 1, j), pt(i + 1, j + 1), pt(i, j + 1)
            for tri in ((a, b, c), (a, c, d)):
                if np.linalg.norm(np.cross(tri[1] - tri[0], tri[2] - tri[0])) < 1e-12:
                    continue
                for v in tri:
                    verts.append(r * v)
                    norms.append(v)
    return _transform(np.array(verts), np.array(norms), world_T_local)
