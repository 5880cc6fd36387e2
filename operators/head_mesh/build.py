"""Assemble the demo head: the skin grid with a split lip seam, hair, brows, eyes, ears, mouth interior and
every shape key."""

from __future__ import annotations

import numpy as np

from .deform import FaceRig, jaw_weight, lip_profile
from .layout import (BASIS_HALF_GAP, BROW, CAVITY, EAR, HAIR, EYE, EYE_R, EYE_X, EYE_Z, LID, MAT_INDEX, MOUTH_HALF_WIDTH,
                     SKIN, TEETH_LO, TEETH_UP, TONGUE, Z_MOUTH_TARGET, DemoHeadMesh, sm)
from .meshing import Builder, orient, warped
from .parts import add_brows, add_ears, add_eyes, add_hair, add_mouth_inside, tongue_tip_weight
from .recipes import make_keys, upper_mask
from .surface import THETA_CHIN, Z_TOP, hair_weight, head_surface, lip_scale

HAIR_VOLUME = 0.0045     # the hair stands this far off the scalp
LID_UNDER = 1.07 * EYE_R  # under the lid shells the socket's skin lies on this sphere


def _front_point(x: float, z: float) -> np.ndarray:
    """The skin point on the front of the head at (x, z)."""
    phi = np.linspace(-1.2, 1.2, 4801)
    p = head_surface(phi, np.full_like(phi, np.arcsin(z / Z_TOP)))
    return p[int(np.argmin(np.abs(p[:, 0] - x) + 10 * (p[:, 1] > 0)))]


def _head_grid(n_around: int, n_rings: int):
    """Skin positions on a (rings, columns) grid, the mouth row index and the columns' angles."""
    phis = warped(n_around, -np.pi, np.pi, [(0.0, 0.65, 4.5)], endpoint=False)
    theta_m = float(np.arcsin(Z_MOUTH_TARGET / Z_TOP))
    thetas = warped(n_rings + 2, -np.pi / 2, np.pi / 2,
                    [(theta_m, 0.16, 5.0), (0.2, 0.16, 3.5), (0.40, 0.07, 3.0), (THETA_CHIN - 0.08, 0.12, 2.5),
                     (-1.4, 0.15, -0.6)], endpoint=True)[1:-1]
    j_m = int(np.argmin(np.abs(thetas - theta_m)))
    th, ph = np.meshgrid(thetas, phis, indexing="ij")
    # pinch the rows around the mouth towards the corners so lip edge loops converge there
    s_ = Z_TOP * (np.sin(th) - np.sin(thetas[j_m]))
    ax_ = np.abs(head_surface(ph, th)[..., 0]) * (np.cos(ph) > 0)
    k = 1.0 - (1.0 - lip_scale(ax_)) * np.exp(-(s_ / 0.016) ** 2) * (th > THETA_CHIN)
    th = np.where(th > THETA_CHIN, np.arcsin(np.clip(np.sin(thetas[j_m]) + s_ * k / Z_TOP, -1, 1)), th)
    return head_surface(ph, th).reshape(-1, 3), j_m, phis


def build_demo_head_mesh(n_around: int = 72, n_rings: int = 60) -> DemoHeadMesh:
    """Build the demo head: basis geometry, faces, materials and every shape key's offsets."""
    B = Builder()
    W = MOUTH_HALF_WIDTH
    pos, j_m, phis = _head_grid(n_around, n_rings)
    grid = np.arange(pos.shape[0]).reshape(n_rings, n_around)
    z_m = float(pos[grid[j_m, 0], 2])
    pole_b = np.array([0.0, 0.010, pos[grid[0], 2].mean()])
    pole_t = np.array([0.0, 0.0, pos[grid[-1], 2].max() + 0.0015])

    # eyes sit in pits carved behind the eyeball; the lid shells cover the pit walls
    eye_c = {}
    for eye in (1, -1):
        y_skin = float(_front_point(eye * EYE_X, EYE_Z)[1])
        c = np.array([eye * EYE_X, y_skin + EYE_R - 0.0045, EYE_Z])
        eye_c[eye] = c
        dx, dz = pos[:, 0] - c[0], pos[:, 2] - c[2]
        q = np.sqrt((dx / (1.12 * EYE_R)) ** 2 + (dz / (1.08 * EYE_R)) ** 2)
        r2 = dx ** 2 + dz ** 2
        # clear the skin from the eyeball where the lids can open (up to the widest, surprised, opening);
        # under the lids only from the lids' sphere, so the socket has no deep step that would shade the skin
        y_eye = np.where(r2 < EYE_R ** 2, c[1] - np.sqrt(np.maximum(EYE_R ** 2 - r2, 0.0)) + 0.0012, -1.0)
        y_lid = np.where(r2 < LID_UNDER ** 2, c[1] - np.sqrt(np.maximum(LID_UNDER ** 2 - r2, 0.0)), -1.0)
        o = np.maximum(sm((dz - 0.0080) / 0.0025), sm((-dz - 0.0060) / 0.0025))
        y_t = (1.0 - o) * y_eye + o * y_lid
        w = sm((1.0 - q) / 0.35) * (pos[:, 1] < 0)
        pos[:, 1] += w * np.maximum(y_t - pos[:, 1], 0.0)

    seam_row = grid[j_m]
    inner_cols = np.nonzero((np.abs(pos[seam_row, 0]) < W) & (pos[seam_row, 1] < 0))[0]
    n_head = pos.shape[0] + 2
    lower_copy = {int(c): n_head + k for k, c in enumerate(inner_cols)}
    gap = BASIS_HALF_GAP * lip_profile(pos[seam_row[inner_cols], 0], W, 1.0)
    low = pos[seam_row[inner_cols]].copy()
    low[:, 2] -= gap
    pos[seam_row[inner_cols], 2] += gap
    head_v = np.vstack([pos, pole_b, pole_t, low])
    B.add_verts(head_v, SKIN)
    faces, face_row, face_col = [], [], []
    for j in range(n_rings - 1):
        for c in range(n_around):
            c1 = (c + 1) % n_around
            top = [grid[j + 1, c], grid[j + 1, c1]]
            if j + 1 == j_m:
                top = [lower_copy.get(c, top[0]), lower_copy.get(c1, top[1])]
            faces.append((grid[j, c], grid[j, c1], top[1], top[0]))
            face_row.append(j)
            face_col.append(c)
    pb, pt = pos.shape[0], pos.shape[0] + 1
    faces += [(pb, grid[0, (c + 1) % n_around], grid[0, c]) for c in range(n_around)]
    faces += [(grid[-1, c], grid[-1, (c + 1) % n_around], pt) for c in range(n_around)]
    ring_of = np.full(len(head_v), -1)
    ring_of[: pos.shape[0]] = np.repeat(np.arange(n_rings), n_around)
    side = np.zeros(len(head_v), np.int8)
    side[ring_of > j_m] = 1
    side[(ring_of >= 0) & (ring_of < j_m)] = -1
    side[pb], side[pt] = -1, 1
    side[seam_row[inner_cols]] = 1
    side[n_head:] = -1

    # lip (vermilion) faces: whole rows next to the seam, which converge at the corners
    mid_col = int(np.argmin(np.abs(phis)))
    mid_s = pos[grid[:, mid_col], 2] - z_m
    n_up = int(np.sum((mid_s > 0) & (mid_s < 0.0085)))
    n_lo = int(np.sum((mid_s < 0) & (mid_s > -0.0100)))
    lip_cols = list(range(int(inner_cols.min()) - 1, int(inner_cols.max()) + 1))
    face_row = np.array(face_row + [-1] * (len(faces) - len(face_row)))
    face_col = np.array(face_col + [-1] * (len(faces) - len(face_col)))
    lip = np.isin(face_col, lip_cols) & (((face_row >= j_m) & (face_row < j_m + n_up))
                                         | ((face_row < j_m) & (face_row >= j_m - n_lo)))
    fa = np.array([f if len(f) == 4 else f + (f[-1],) for f in faces])
    # well under the hair cap the scalp is dark too (no skin shows through the cap's gaps)
    scalp = hair_weight(head_v[fa].mean(1) - np.array([0.0, 0.0, 0.02])) > 0.99
    mats = np.where(lip, MAT_INDEX["Lips"], np.where(scalp, MAT_INDEX["Hair"], MAT_INDEX["Skin"]))
    B.add_faces(orient(head_v, faces, [0.0, 0.01, -0.01]), mats)
    seam = np.zeros(len(head_v), bool)
    seam[seam_row[inner_cols]] = True
    seam[n_head:] = True
    y_seam = float(pos[seam_row[mid_col], 1])
    corner_cols = [int(inner_cols.max()) + 1, int(inner_cols.min()) - 1]
    landmarks = {
        "upper_lip_mid": int(seam_row[mid_col]),
        "lower_lip_mid": int(lower_copy[mid_col]),
        "mouth_corner_left": int(seam_row[corner_cols[0]]),
        "mouth_corner_right": int(seam_row[corner_cols[1]]),
    }

    lids = add_eyes(B, eye_c, landmarks)
    add_brows(B, landmarks)
    ear_anchor = {}
    for side_ in (1, -1):
        phi = np.linspace(0.0, side_ * np.pi, 2001)
        ring = head_surface(phi, np.full_like(phi, np.arcsin(0.006 / Z_TOP)))
        hit = ring[int(np.argmax(side_ * ring[:, 0] - 3.0 * np.abs(ring[:, 1] - 0.006)))]
        ear_anchor[side_] = hit - np.array([side_ * 0.004, 0.0, 0.0])
    add_ears(B, ear_anchor)
    add_hair(B, volume=HAIR_VOLUME)
    t0, tv = add_mouth_inside(B, y_seam, z_m)
    t_front = np.zeros(B.n)
    t_front[t0:] = tongue_tip_weight(tv, y_seam)

    verts = np.vstack(B.verts)
    part = np.concatenate(B.part)
    n = len(verts)
    side_all = np.zeros(n, np.int8)
    side_all[: len(side)] = side
    seam_all = np.zeros(n, bool)
    seam_all[: len(seam)] = seam
    rig = FaceRig(verts, part, side_all, seam_all, z_m, y_seam, lids, eye_c, t_front)

    keys = make_keys(rig)
    mask = upper_mask(rig)
    groups = {
        "eyes": (part == EYE).astype(float),
        "eyelids": (part == LID).astype(float),
        "ears": (part == EAR).astype(float),
        "brows": (part == BROW).astype(float),
        "hair": (part == HAIR).astype(float),
        "mouth_inside": np.isin(part, (CAVITY, TEETH_UP, TEETH_LO, TONGUE)).astype(float),
        "jaw": jaw_weight(rig),
        "upper_face": mask,
    }
    return DemoHeadMesh(verts, B.faces, np.asarray(B.mats, np.int32), keys, landmarks, groups)
