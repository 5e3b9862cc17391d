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
