"""Mesh-building helpers: vertex/face accumulation, grids, UV spheres, face orientation."""

from __future__ import annotations

import numpy as np


def warped(n: int, lo: float, hi: float, bumps, endpoint: bool) -> np.ndarray:
    """n samples in [lo, hi] whose density follows 1 + sum of Gaussian bumps (c, width, gain)."""
    t = np.linspace(lo, hi, 8001)
    d = np.ones_like(t)
    for c, w, a in bumps:
        d += a * np.exp(-((t - c) / w) ** 2)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (d[1:] + d[:-1]) * np.diff(t))])
    cdf /= cdf[-1]
    return np.interp(np.linspace(0.0, 1.0, n, endpoint=endpoint), cdf, t)


class Builder:
    def __init__(self) -> None:
        self.verts: list[np.ndarray] = []
        self.faces: list[tuple[int, ...]] = []
        self.mats: list[int] = []
        self.part: list[np.ndarray] = []
        self.n = 0

    def add_verts(self, v: np.ndarray, part: int) -> int:
        start = self.n
        self.verts.append(np.asarray(v, float).reshape(-1, 3))
        self.part.append(np.full(len(self.verts[-1]), part, np.int8))
        self.n += len(self.verts[-1])
        return start

    def add_faces(self, faces, mat) -> None:
        mats = np.broadcast_to(np.asarray(mat), (len(faces),))
        for f, m in zip(faces, mats):
            self.faces.append(tuple(int(i) for i in f))
            self.mats.append(int(m))


def grid_faces(idx: np.ndarray, wrap: bool) -> list[tuple[int, ...]]:
    """Quads over a (rows, cols) index grid; rows ascend along the second tangent."""
    rows, cols = idx.shape
    out = []
    for r in range(rows - 1):
        for c in range(cols if wrap else cols - 1):
            c1 = (c + 1) % cols
            out.append((idx[r, c], idx[r, c1], idx[r + 1, c1], idx[r + 1, c]))
    return out


def orient(verts: np.ndarray, faces: list[tuple[int, ...]], ref, inward: bool = False) -> list[tuple[int, ...]]:
    """Flip faces whose normal points towards `ref` (a point or per-face points), or away when inward."""
    out = []
    ref = np.asarray(ref, float)
    for k, f in enumerate(faces):
        p = verts[list(f)]
        if len(f) == 4:
            n = np.cross(p[2] - p[0], p[3] - p[1])
        else:
            n = np.cross(p[1] - p[0], p[2] - p[0])
        r = ref if ref.ndim == 1 else ref[k]
        d = float(np.dot(n, p.mean(0) - r))
        out.append(f[::-1] if (d < 0) != inward else f)
    return out


def uv_sphere(n_seg: int, n_ring: int, max_polar: float = np.pi):
    """Unit sphere around local +Z (pole at +Z); rings up to max_polar. Returns dirs, polar, faces (local)."""
    polars = np.linspace(0.0, np.pi, n_ring + 1)[1:-1]
    polars = polars[polars <= max_polar + 1e-9]
    t = np.linspace(0.0, 2 * np.pi, n_seg, endpoint=False)
    a, tt = np.meshgrid(polars, t, indexing="ij")
    dirs = np.stack([np.sin(a) * np.cos(tt), np.sin(a) * np.sin(tt), np.cos(a)], -1).reshape(-1, 3)
    polar = a.reshape(-1)
    idx = np.arange(len(dirs)).reshape(len(polars), n_seg)
    faces = grid_faces(idx, wrap=True)
    top = len(dirs)
    dirs = np.vstack([dirs, [[0.0, 0.0, 1.0]]])
    polar = np.append(polar, 0.0)
    faces += [(top, idx[0, (c + 1) % n_seg], idx[0, c]) for c in range(n_seg)]
    if len(polars) == n_ring - 1:
        bot = len(dirs)
        dirs = np.vstack([dirs, [[0.0, 0.0, -1.0]]])
        polar = np.append(polar, np.pi)
        faces += [(idx[-1, c], idx[-1, (c + 1) % n_seg], bot) for c in range(n_seg)]
    return dirs, polar, faces


def front_axis(d: np.ndarray) -> np.ndarray:
    """Rotate local +Z onto world -Y (front)."""
    return np.stack([d[:, 0], -d[:, 2], d[:, 1]], -1)


def back_axis(d: np.ndarray) -> np.ndarray:
    """Rotate local +Z onto world +Y (back)."""
    return np.stack([d[:, 0], d[:, 2], -d[:, 1]], -1)

