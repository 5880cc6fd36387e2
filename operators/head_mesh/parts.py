"""The head's separate shells: eyeballs, eyelids, mouth bowl, teeth, tongue and ears."""

from __future__ import annotations

import numpy as np

from .layout import BROW, BROW_Z, CAVITY, EAR, EYE, EYE_R, HAIR, LID, MAT_INDEX, TEETH_LO, TEETH_UP, TONGUE, sm
from .meshing import Builder, back_axis, front_axis, grid_faces, orient, uv_sphere
from .surface import Z_TOP, front_points, hairline, head_surface

LID_ROWS, LID_COLS = 7, 15
LID_SPREAD = np.radians(82.0)


def lid_positions(lids: dict, eye_c: dict, eye: int, which: str, amount: float) -> tuple[np.ndarray, np.ndarray]:
    """A lid shell's vertex indices and positions when `amount` closed (0 = rest, 1 = closed, < 0 = wide)."""
    idx, frac, psi = lids[eye][which]
    c = eye_c[eye]
    rad = np.full(len(frac), EYE_R * (1.13 if which == "upper" else 1.10))
    base_open = np.radians(15.0 if which == "upper" else 21.0)
    span = np.radians(38.0 if which == "upper" else 19.0)
    taper = np.cos(np.clip(psi / LID_SPREAD, -1, 1) * np.pi / 2) ** 0.6
    edge = np.pi / 2 - (base_open - amount * span) * taper
    beta = np.radians(12.0) + frac * (edge - np.radians(12.0))
    sgn = 1.0 if which == "upper" else -1.0
    d = np.stack([np.sin(beta) * np.sin(psi), -np.sin(beta) * np.cos(psi), sgn * np.cos(beta)], -1)
    return idx, c + rad[:, None] * d


def add_eyes(B: Builder, eye_c: dict, landmarks: dict) -> dict:
    """Eyeballs facing front (iris and pupil by polar angle) and the two lid shells of each eye."""
    lids: dict = {}
    for eye in (1, -1):
        c = eye_c[eye]
        d, polar, f = uv_sphere(20, 14)
        pts = c + EYE_R * front_axis(d)
        v0 = B.add_verts(pts, EYE)
        for face in orient(pts, f, c):
            pa = polar[list(face)].mean()
            mat = "Pupil" if pa < 0.20 else "Iris" if pa < 0.50 else "Sclera"
            B.add_faces([tuple(v0 + i for i in face)], MAT_INDEX[mat])
        lids[eye] = {}
        for which in ("upper", "lower"):
            frac = np.repeat(np.linspace(0, 1, LID_ROWS), LID_COLS)
            psi = np.tile(np.linspace(-LID_SPREAD, LID_SPREAD, LID_COLS), LID_ROWS)
            idx = np.arange(B.n, B.n + LID_ROWS * LID_COLS)
            lids[eye][which] = (idx, frac, psi)
            _, lp = lid_positions(lids, eye_c, eye, which, 0.0)
            B.add_verts(lp, LID)
            f = grid_faces(np.arange(LID_ROWS * LID_COLS).reshape(LID_ROWS, LID_COLS), wrap=False)
            B.add_faces([tuple(idx[0] + i for i in face) for face in orient(lp, f, c)], MAT_INDEX["Skin"])
            edge = idx[(LID_ROWS - 1) * LID_COLS + LID_COLS // 2]
            landmarks[f"{which}_lid_{'left' if eye > 0 else 'right'}"] = int(edge)
    return lids


def add_mouth_inside(B: Builder, y_seam: float, z_m: float) -> tuple[int, np.ndarray]:
    """A dark bowl behind the lips, upper and lower teeth arches, and the tongue. Returns the tongue's first
    vertex and its vertices (for the tip weight)."""
    cav_c = np.array([0.0, y_seam + 0.016, z_m - 0.004])
    d, _, f = uv_sphere(18, 12, max_polar=np.radians(90))
    cv = cav_c + back_axis(d) * np.array([0.029, 0.028, 0.020])
    v0 = B.add_verts(cv, CAVITY)
    B.add_faces([tuple(v0 + i for i in face) for face in orient(cv, f, cav_c, inward=True)], MAT_INDEX["Mouth"])

    # teeth: a horseshoe of boxes just behind the lips; the front incisors show when the lips part
    for part, z0, z1, ra, dy in ((TEETH_UP, z_m + 0.0006, z_m + 0.0085, 0.021, 0.0042),
                                 (TEETH_LO, z_m - 0.010, z_m - 0.0022, 0.019, 0.0062)):
        psi = np.linspace(-np.radians(62), np.radians(62), 17)
        tv = []
        for a in psi:
            drop = 0.0012 * (np.abs(a) / np.radians(62)) ** 2      # the arch curves away from the lips sideways
            for rr, zz in ((0.0, z0), (0.0, z1), (0.003, z1), (0.003, z0)):
                rad = ra + rr
                zz = zz + (drop if part == TEETH_UP and zz == z0 else -drop if part == TEETH_LO and zz == z1 else 0)
                tv.append([rad * np.sin(a), y_seam + dy + ra - rad * np.cos(a), zz])
        tv = np.array(tv)
        v0 = B.add_verts(tv, part)
        idx = np.arange(len(tv)).reshape(len(psi), 4)
        f = grid_faces(idx, wrap=True)
        centers = tv.reshape(len(psi), 4, 3).mean(1)
        ref = np.array([centers[min(face) // 4] * 0.5 + centers[max(face) // 4] * 0.5 for face in f])
        f = orient(tv, f, ref)
        f += [(0, 1, 2, 3)[::-1], tuple(idx[-1])]
        # the back teeth are in the mouth's shade (Workbench casts none): a wide smile shows no bright ends
        seg = np.array([min(face) // 4 for face in f], float)
        seg[-2:] = (0, len(psi) - 1)
        back = np.abs(np.interp(seg + 0.5, np.arange(len(psi)), psi)) > np.radians(44)
        B.add_faces([tuple(v0 + i for i in face) for face in f], np.where(back, MAT_INDEX["Mouth"], MAT_INDEX["Teeth"]))

    tc = np.array([0.0, y_seam + 0.024, z_m - 0.0085])
    d, _, f = uv_sphere(16, 10)
    tv = tc + d * np.array([0.0150, 0.017, 0.0048])
    tv[:, 2] += 0.004 * (1 - (d[:, 0]) ** 2) * (d[:, 2] > 0)    # domed back of the tongue
    v0 = B.add_verts(tv, TONGUE)
    B.add_faces([tuple(v0 + i for i in face) for face in orient(tv, f, tc)], MAT_INDEX["Tongue"])
    return v0, tv


def tongue_tip_weight(tv: np.ndarray, y_seam: float) -> np.ndarray:
    return sm((y_seam + 0.028 - tv[:, 1]) / 0.018)


def add_ears(B: Builder, anchors: dict) -> None:
    """An ear on each side: a flattened shell tilted back, with a rim (helix), a hollow (concha) and a lobe.
    `anchors`: side (+1/-1) -> the point on the skin the ear's root sits on."""
    d, polar, f = uv_sphere(20, 14)
    # a disc in (depth = y, height = z), thickness along the sphere's pole = outward
    h, dep, thick = 0.031, 0.018, 0.0085
    yy, zz, xx = d[:, 0], d[:, 1], d[:, 2]           # xx: along the pole = outward
    r = np.sqrt(yy ** 2 + zz ** 2)
    shape_y = dep * yy * (1.0 - 0.25 * sm((-zz - 0.2) / 0.8))   # narrower towards the lobe
    shape_z = h * zz
    out0 = thick * xx
    out = out0.copy()
    # the concha: the outer face dips in inside the rim
    out -= 0.010 * np.exp(-((r / 0.62) ** 4)) * (xx > 0) * (1 - 0.6 * sm((-zz - 0.3) / 0.5))
    out += 0.003 * np.exp(-(((r - 0.9) / 0.12) ** 2)) * (xx > 0)          # the helix rim stands out a little
    for side in (1, -1):
        a = anchors[side]
        tilt = np.radians(-14.0)                       # top of the ear leans back
        py = shape_y * np.cos(tilt) - shape_z * np.sin(tilt)
        pz = shape_y * np.sin(tilt) + shape_z * np.cos(tilt)
        flare = np.radians(20.0)                       # the back edge stands off the head
        def place(o):
            px = o * np.cos(flare) + np.maximum(py, 0) * np.sin(flare)
            return np.stack([a[0] + side * px, a[1] + py + 0.004, a[2] + pz], -1)

        pts = place(out)
        v0 = B.add_verts(pts, EAR)
        # oriented on the undented shell: the concha's dip would fool the outward test
        faces = orient(place(out0), f, np.array([a[0], a[1] + 0.004, a[2]]))
        B.add_faces([tuple(v0 + i for i in face) for face in faces], MAT_INDEX["Skin"])


def add_hair(B: Builder, n_around: int = 72, n_rows: int = 16, volume: float = 0.0045) -> None:
    """A cap of hair over the scalp: its lower edge runs exactly along the hairline, its volume grows from the
    edge (so the edge meets the skin) to `volume` over the crown."""
    phi = np.linspace(-np.pi, np.pi, n_around, endpoint=False)
    t0 = np.arcsin(np.clip(hairline(phi) / Z_TOP, -1, 1))
    u = np.linspace(0.0, 1.0, n_rows + 1)[:-1] ** 1.3
    th = t0[None, :] + u[:, None] * (np.pi / 2 - 0.02 - t0[None, :])
    ph = np.broadcast_to(phi, th.shape)
    p = head_surface(ph, th).reshape(-1, 3)
    centre = np.array([0.0, 0.004, 0.012])
    radial = p - centre
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    lift = 0.0006 + (volume - 0.0006) * sm(np.repeat(u, n_around) / 0.25)
    p = p + lift[:, None] * radial
    top = head_surface(np.array([0.0]), np.array([np.pi / 2]))[0] + np.array([0.0, 0.0, volume])
    v0 = B.add_verts(np.vstack([p, top]), HAIR)
    idx = np.arange(n_rows * n_around).reshape(n_rows, n_around)
    faces = grid_faces(idx, wrap=True)
    faces += [(idx[-1, c], idx[-1, (c + 1) % n_around], len(p)) for c in range(n_around)]
    faces = orient(np.vstack([p, top]), faces, centre)
    B.add_faces([tuple(v0 + i for i in face) for face in faces], MAT_INDEX["Hair"])


def add_brows(B: Builder, landmarks: dict, n_along: int = 18, n_across: int = 5) -> None:
    """Each brow a thin strip lying on the brow ridge: thick and low at the inner end, arched, tapering to the
    temple; its edges touch the skin, its middle stands off it a little (it moves with the skin under it)."""
    u = np.linspace(0.0, 1.0, n_along)
    bx = 0.012 + 0.041 * u
    arch = BROW_Z + 0.0032 * np.exp(-((bx - 0.036) / 0.012) ** 2) - 0.0024 * sm((bx - 0.044) / 0.010)
    half = 0.0040 * (1.0 - 0.55 * sm((u - 0.35) / 0.65)) * (0.55 + 0.45 * sm(u / 0.12))
    v = np.linspace(-1.0, 1.0, n_across)
    for side in (1, -1):
        xx = np.repeat(side * bx, n_across)
        zz = (arch[:, None] + half[:, None] * v[None, :]).ravel()
        p = front_points(xx, zz)
        lift = 0.0003 + 0.0012 * np.tile(1.0 - v ** 2, n_along)
        p[:, 1] -= lift
        v0 = B.add_verts(p, BROW)
        idx = np.arange(n_along * n_across).reshape(n_along, n_across)
        faces = orient(p, grid_faces(idx, wrap=False), p.mean(0) + np.array([0.0, 0.05, 0.0]))
        B.add_faces([tuple(v0 + i for i in face) for face in faces], MAT_INDEX["Brows"])
        peak = int(np.argmin(np.abs(bx - 0.030)))
        landmarks["brow_left" if side > 0 else "brow_right"] = int(v0 + idx[peak, n_across // 2])
