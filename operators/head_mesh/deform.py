"""The face rig: a displacement field per set of parameters (jaw, lips, corners, brows, lids, tongue)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .layout import BASIS_HALF_GAP, BROW, BROW_Z, CAVITY, EYE, HAIR, HINGE, MOUTH_HALF_WIDTH, SKIN, TEETH_LO, TONGUE, g, sm
from .parts import lid_positions


@dataclass
class FaceRig:
    v: np.ndarray
    part: np.ndarray
    side: np.ndarray          # +1 upper lip side, -1 lower, 0 elsewhere on the seam row
    seam: np.ndarray          # bool, on the lip seam
    z_m: float
    y_seam: float
    lids: dict                # eye side (+1/-1) -> {"upper"/"lower": (indices, frac, psi)}
    eye_c: dict               # eye side -> centre
    tongue_front: np.ndarray  # (N,) weight of the tongue tip


def lip_profile(x, w, p):
    return np.clip(1.0 - (x / w) ** 2, 0.0, 1.0) ** p


def jaw_weight(r: FaceRig) -> np.ndarray:
    v = r.v
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    s = z - r.z_m
    ax = np.abs(x)
    W = MOUTH_HALF_WIDTH
    # lips: lower side follows the jaw, but both lips meet at the corners (lens-shaped opening)
    q = np.clip(1.0 - (ax / (1.04 * W)) ** 2, 0.0, 1.0) ** 0.45
    lens = 0.5 * (1.0 - q) * np.exp(-np.abs(s) / 0.008)
    crisp = np.where(r.side < 0, 1.0 - lens, np.where(r.side > 0, lens, (s < 0).astype(float)))
    crisp = np.where(r.seam & (r.side == 0), 0.5, crisp)
    beyond = np.maximum(ax - W, 0.0)
    s0 = 0.05 * beyond
    tw = 0.0025 + 0.08 * beyond   # the cheeks stretch, the face above the mouth line stays
    smooth = 1.0 / (1.0 + np.exp((s - s0) / tw))
    c = sm((ax - 0.80 * W) / (0.2 * W))   # from the corner out the skin follows the jaw smoothly (no fold)
    near_lips = sm((0.014 - np.abs(s)) / 0.006)
    c = np.maximum(c, 1.0 - near_lips)
    w = (1.0 - c) * crisp + c * smooth
    w *= sm((0.035 - y) / 0.045) * sm((z + 0.130) / 0.022)   # the throat and neck stay put
    w = np.where(r.part == SKIN, w, 0.0)
    w = np.where(np.isin(r.part, (TEETH_LO, TONGUE)), 1.0, w)
    cav = r.part == CAVITY
    w = np.where(cav, 1.0 / (1.0 + np.exp((s + 0.001) / 0.0035)), w)
    return w


def rot_x(p, h, ang):
    c, s = np.cos(ang), np.sin(ang)
    q = p - h
    return np.stack([q[:, 0], c * q[:, 1] - s * q[:, 2], s * q[:, 1] + c * q[:, 2]], -1) + h


def rig_offsets(r: FaceRig, **p) -> np.ndarray:
    """Displacement field for a set of rig parameters (metres / degrees / unit amounts)."""
    v = r.v
    n = len(v)
    off = np.zeros((n, 3))
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    ax = np.abs(x)
    sx = np.sign(x)
    W = MOUTH_HALF_WIDTH
    skin = np.isin(r.part, (SKIN, BROW, HAIR)).astype(float)   # brows and hair move with the skin they lie on
    s = np.where(r.seam, r.side * 1e-4, z - r.z_m)
    up = (r.side > 0) | ((~r.seam) & (s > 0))
    lo = (r.side < 0) | ((~r.seam) & (s < 0))
    get = p.get

    # lips: mouth width (corners in/out), protrusion, opening beyond the jaw
    # the mouth's bowl widens with the lips, so a wide smile still opens onto its dark inside
    widening = skin + 0.8 * (r.part == CAVITY) * (np.abs(x) > 0.5 * W)
    width = get("width", 0.0)
    if width:
        fall = 0.016 if width > 0 else 0.008
        hx = np.where(ax <= W, x / W, sx * np.exp(-((ax - W) / fall) ** 2))
        vs = np.exp(-(s / 0.016) ** 2)
        off[:, 0] += width * hx * vs * widening
        off[:, 1] += 0.45 * width * np.abs(hx) * vs * skin
    prot = get("protrude", 0.0)
    if prot:
        core = g(x, s, 0, 0, 0.9 * W, 0.011) * sm((0.03 - np.abs(s)) / 0.01)
        off[:, 1] -= prot * (core + 0.35 * g(x, s, 0, -0.003, 0.032, 0.026)) * skin
    pw = get("pw", 1.0)
    wr = get("wr", 1.0)
    fu = np.exp(-np.maximum(s, 0) / 0.011)
    fl = np.exp(-np.maximum(-s, 0) / 0.011)
    prof = lip_profile(x, W * wr, pw)
    up_amt, lo_amt = get("up", 0.0), get("lo", 0.0)
    off[:, 2] += up_amt * prof * fu * up * skin
    off[:, 2] -= lo_amt * prof * fl * lo * skin
    # open lips also roll slightly outward
    off[:, 1] -= 0.25 * (up_amt * fu * up + lo_amt * fl * lo) * prof * skin * sm((0.012 - np.abs(s)) / 0.006)

    press = get("press", 0.0)
    if press:
        gap = BASIS_HALF_GAP * lip_profile(x, W, 1.0)
        near = sm((0.012 - np.abs(s)) / 0.006) * lip_profile(x, 1.1 * W, 0.5)
        off[:, 2] -= press * np.where(r.seam, r.side * gap, np.sign(s) * 0.0010 * near * np.exp(-np.abs(s) / 0.006)) * skin
        off[:, 1] += press * 0.0020 * near * skin

    tuck = get("tuck", 0.0)
    if tuck:
        lw = lo * lip_profile(x, 1.05 * W, 0.7) * skin
        off[:, 2] += tuck * 0.0034 * lw * np.exp(-np.maximum(-s, 0) / 0.010)
        off[:, 1] += tuck * 0.0055 * lw * np.exp(-np.maximum(-s, 0) / 0.004)

    cz, cx = get("corner_z", 0.0), get("corner_x", 0.0)
    if cz or cx:
        wc = g(ax, s, W, 0.0, 0.011, 0.011) + 0.45 * g(ax, s, W + 0.012, 0.008, 0.016, 0.018)
        wc = wc * np.where(ax < W, sm(ax / W) ** 0.5, 1.0)
        off[:, 0] += sx * cx * wc * (widening - skin)
        wc = wc * skin
        off[:, 2] += cz * wc
        off[:, 0] += sx * cx * wc
        off[:, 1] += -0.3 * abs(cz) * wc + 0.3 * cx * wc
    cheek = get("cheek", 0.0)
    if cheek:
        wk = g(ax, z, 0.036, -0.016, 0.016, 0.016) * skin
        off[:, 2] += cheek * wk
        off[:, 1] -= 0.6 * cheek * wk
    snarl = get("snarl", 0.0)
    if snarl:
        ws = up * g(ax, s, 0.45 * W, 0.0, 0.014, 0.02) * np.exp(-np.maximum(s, 0) / 0.012) * skin
        off[:, 2] += snarl * ws
        off[:, 1] -= 0.3 * snarl * ws
    wrinkle = get("wrinkle", 0.0)
    if wrinkle:
        wn = g(ax, z, 0.012, -0.010, 0.009, 0.012) * skin
        off[:, 2] += 0.0025 * wrinkle * wn
        off[:, 1] -= 0.0015 * wrinkle * wn
        off[:, 1] -= 0.0012 * wrinkle * g(x, z, 0, 0.012, 0.009, 0.008) * skin

    # tongue
    tf = r.tongue_front
    t_out, t_up = get("tongue_out", 0.0), get("tongue_up", 0.0)
    off[:, 1] -= (0.013 * t_out + 0.002 * t_up) * tf
    off[:, 2] += (0.0025 * t_out + 0.0065 * t_up) * tf

    # brows: inner and outer parts, each side on its own (+1 = the character's left = +X)
    zb = BROW_Z
    vb = np.where(z < zb, np.exp(-((z - zb) / 0.010) ** 2), np.exp(-((z - zb) / 0.030) ** 2))
    vb *= sm((0.02 - y) / 0.04) * skin
    inner = np.exp(-((ax - 0.012) / 0.016) ** 2) * vb
    outer = np.exp(-((ax - 0.044) / 0.016) ** 2) * vb
    left = sm((x + 0.008) / 0.016)
    b_sq = get("brow_squeeze", 0.0)
    b_dn_side = {}
    for eye, tag, half in ((1, "L", left), (-1, "R", 1.0 - left)):
        b_in = get(f"brow_inner_{tag}", get("brow_inner", 0.0))
        b_out = get(f"brow_outer_{tag}", get("brow_outer", 0.0))
        b_dn = get(f"brow_down_{tag}", get("brow_down", 0.0))
        b_dn_side[eye] = b_dn
        off[:, 2] += half * (b_in * inner + b_out * outer - b_dn * (inner + 0.6 * outer))
        off[:, 1] -= half * 0.3 * b_dn * inner
    off[:, 0] -= sx * b_sq * inner

    # eyelids (per eye: +1 = character's left = +X)
    for eye in (1, -1):
        for which, key in (("upper", "lid_u"), ("lower", "lid_l")):
            amt = get(f"{key}_{'L' if eye > 0 else 'R'}", get(key, 0.0))
            if amt:
                idx, pos = lid_positions(r.lids, r.eye_c, eye, which, amt)
                _, base = lid_positions(r.lids, r.eye_c, eye, which, 0.0)
                off[idx] += pos - base
        if b_dn_side[eye]:  # lowered brows also pull the upper lid down a little
            idx, pos = lid_positions(r.lids, r.eye_c, eye, "upper", 0.25 * b_dn_side[eye] / 0.004)
            _, base = lid_positions(r.lids, r.eye_c, eye, "upper", 0.0)
            off[idx] += pos - base

    # gaze: turn each eyeball about its centre (degrees; up, and towards the character's left = +X)
    for eye, tag in ((1, "L"), (-1, "R")):
        up, side = get(f"look_up_{tag}", 0.0), get(f"look_left_{tag}", 0.0)
        if up or side:
            sel = (r.part == EYE) & (np.sign(x) == eye)
            p0 = v[sel] - r.eye_c[eye]
            p1 = rot_x(p0, np.zeros(3), -np.radians(up))
            a = np.radians(side)
            p1 = np.stack([p1[:, 0] * np.cos(a) - p1[:, 1] * np.sin(a),
                           p1[:, 0] * np.sin(a) + p1[:, 1] * np.cos(a), p1[:, 2]], -1)
            off[sel] += p1 - p0

    # jaw last: rotate the lower face about the hinge, applied to already displaced points
    jaw = get("jaw", 0.0)
    if jaw:
        w = jaw_weight(r)
        moved = v + off
        off += w[:, None] * (rot_x(moved, HINGE, np.radians(jaw)) - moved)
    return off

