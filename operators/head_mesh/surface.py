"""The head's skin surface: skull, jaw, under-chin and neck, the relief of the face and the hairline,
as functions of the grid's angles (phi around, 0 at the front; theta up)."""

from __future__ import annotations

import numpy as np

from .layout import BROW_Z, EYE_X, EYE_Z, MOUTH_HALF_WIDTH, Z_MOUTH_TARGET, g, sm

Z_TOP = 0.118                # crown height; z = Z_TOP * sin(theta) on the skull
Z_CHIN = -0.098              # the ring where the jaw turns under towards the throat
THETA_CHIN = float(np.arcsin(Z_CHIN / Z_TOP))
Z_THROAT, Z_NECK_BOTTOM = -0.128, -0.215
HALF_WIDTH, FRONT_DEPTH, BACK_DEPTH = 0.076, 0.092, 0.100

# Sculpting tables over height z: side width, front depth and back depth as factors of the ellipsoid,
# the jaw's taper towards the chin (front only) and the squareness of the cross-section.
_ZS = np.array([-0.10, -0.08, -0.06, -0.04, -0.02, 0.0, 0.03, 0.06, 0.09, 0.11, 0.12])
_KX = np.array([1.30, 1.08, 0.96, 0.92, 0.91, 0.91, 0.96, 1.07, 1.18, 1.28, 1.28])
_KF = np.array([1.40, 1.30, 1.16, 1.08, 1.02, 1.00, 0.99, 1.10, 1.24, 1.34, 1.34])
_KB = np.array([1.00, 0.88, 0.84, 0.88, 0.94, 0.98, 1.06, 1.18, 1.30, 1.34, 1.34])
_JAW = np.array([0.52, 0.36, 0.20, 0.08, 0.02, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
_SQUARE = np.array([2.3, 2.5, 2.5, 2.4, 2.3, 2.3, 2.4, 2.5, 2.4, 2.2, 2.0])


def _smooth(table: np.ndarray, sigma: float = 0.010):
    """A sculpting table as a smooth function of z (a linear interpolation has creases at its nodes, which show
    as rings in the shading)."""
    fine = np.linspace(_ZS[0] - 0.05, _ZS[-1] + 0.05, 561)
    lin = np.interp(fine, _ZS, table)
    k = np.exp(-0.5 * ((fine[:, None] - fine[None, :]) / sigma) ** 2)
    smooth = (k @ lin) / k.sum(axis=1)
    return lambda z: np.interp(z, fine, smooth)


_kx, _kf, _kb, _jaw, _square = (_smooth(t) for t in (_KX, _KF, _KB, _JAW, _SQUARE))


def lip_scale(ax):
    """Vertical scale of the lips across the mouth: 1 in the middle, pinched at the corners."""
    W = MOUTH_HALF_WIDTH
    inside = 1.0 - 0.72 * sm((ax - 0.3 * W) / (0.7 * W))
    return np.where(ax <= W, inside, 0.28 + 0.72 * sm((ax - W) / (1.2 * W)))


def face_dy(x, z):
    """Forward (-Y) relief of the face features as a function of front-projected (x, z)."""
    ax = np.abs(x)
    zm = Z_MOUTH_TARGET
    dy = np.zeros_like(x)
    dy -= 0.008 * g(x, z, 0, zm - 0.004, 0.030, 0.028)             # muzzle
    zn = zm + (z - zm) / lip_scale(ax)
    inmouth = sm((1.1 * MOUTH_HALF_WIDTH - ax) / (0.3 * MOUTH_HALF_WIDTH))
    dy -= 0.0050 * g(x, zn, 0, zm + 0.0050, 0.022, 0.0042) * inmouth   # upper lip
    dy -= 0.0060 * g(x, zn, 0, zm - 0.0058, 0.021, 0.0050) * inmouth   # lower lip
    dy += 0.0032 * g(x, zn, 0, zm, 0.026, 0.0018) * inmouth            # lips roll in towards the seam
    dy += 0.0012 * g(x, zn, 0, zm + 0.0098, 0.020, 0.0012) * inmouth   # a crisp border above the upper lip
    dy += 0.0040 * g(x, z, 0, zm - 0.018, 0.017, 0.0042)           # crease under the lower lip
    dy += 0.0014 * g(x, z, 0, zm + 0.015, 0.0042, 0.007)           # philtrum groove
    dy += 0.0030 * g(ax, z, 0.030, zm + 0.010, 0.006, 0.020) * sm((z - zm + 0.01) / 0.02)  # nasolabial folds
    # nose: ridge height and half-width along z
    zs = np.array([-0.027, -0.021, -0.013, 0.0, 0.024, 0.040])
    h = np.interp(z, zs, [0.0, 0.013, 0.025, 0.016, 0.005, 0.0])
    w = np.interp(z, zs, [0.013, 0.012, 0.010, 0.008, 0.0065, 0.007])
    dy -= h * np.exp(-(x / w) ** 2)
    dy -= 0.0080 * g(ax, z, 0.0125, -0.018, 0.006, 0.0055)          # nostril wings
    dy += 0.0095 * g(ax, z, EYE_X, EYE_Z, 0.016, 0.013)             # eye sockets
    brow = np.exp(-((z - (BROW_Z + 0.003 * g(ax, 0, 0.03, 0, 0.02, 1))) / 0.0065) ** 2)
    dy -= 0.0060 * brow * sm((ax - 0.004) / 0.012) * sm((0.062 - ax) / 0.015)   # brow ridges
    dy -= 0.0020 * g(x, z, 0, BROW_Z + 0.002, 0.008, 0.010)        # glabella
    dy += 0.0030 * g(ax, z, 0.058, 0.030, 0.010, 0.020)             # temples
    dy -= 0.0070 * g(ax, z, 0.044, -0.004, 0.014, 0.012)            # cheekbones
    dy += 0.0030 * g(ax, z, 0.046, -0.040, 0.012, 0.016)            # a little hollow under the cheekbones
    dy -= 0.0080 * g(x, z, 0, -0.088, 0.016, 0.011)                 # chin
    return dy


def skull(phi, theta):
    """The head above the chin ring: a sculpted, slightly square ellipsoid with the face relief."""
    c = np.cos(theta)
    z = Z_TOP * np.sin(theta)
    n = _square(z)
    sp, cp = np.sin(phi), np.cos(phi)
    spn = np.sign(sp) * np.abs(sp) ** (2.0 / n)
    cpn = np.sign(cp) * np.abs(cp) ** (2.0 / n)
    x = HALF_WIDTH * c * _kx(z) * spn
    depth = np.where(cp > 0, FRONT_DEPTH * _kf(z), BACK_DEPTH * _kb(z))
    y = -depth * c * cpn
    x = x * (1.0 - _jaw(z) * sm((cp - 0.05) / 0.75))   # the jaw narrows towards the chin
    y = y + face_dy(x, z) * sm(-y / 0.045)
    return np.stack([x, y, z], -1)


def _neck_ring(phi, z):
    """The neck's cross-section at height z: an ellipse behind the jaw, widening a little to the shoulders."""
    flare = sm((Z_THROAT - 0.04 - z) / 0.06)
    rx = 0.053 + 0.026 * flare
    front, back = 0.044 + 0.004 * flare, 0.060 + 0.010 * flare
    y0 = 0.5 * (back - front)
    ry = 0.5 * (back + front)
    return np.stack([rx * np.sin(phi), y0 - ry * np.cos(phi), z + 0 * phi], -1)


def head_surface(phi, theta):
    """Skin position for grid angles: skull above THETA_CHIN, then the underside of the jaw to the throat
    (nearly level first, so the jaw line reads), then the neck down to Z_NECK_BOTTOM."""
    phi, theta = np.broadcast_arrays(np.asarray(phi, float), np.asarray(theta, float))
    out = skull(phi, np.maximum(theta, THETA_CHIN))
    below = theta < THETA_CHIN
    if below.any():
        p, t = phi[below], theta[below]
        u = (THETA_CHIN - t) / (THETA_CHIN + np.pi / 2)     # 0 at the chin ring, 1 at the bottom
        jaw = skull(p, np.full_like(t, THETA_CHIN))
        u1 = 0.42
        v = np.clip(u / u1, 0.0, 1.0)
        throat = _neck_ring(p, np.full_like(t, Z_THROAT))
        ease = 1.0 - (1.0 - v) ** 2
        under = jaw + (throat - jaw) * ease[:, None]
        under[:, 2] = jaw[:, 2] + (Z_THROAT - jaw[:, 2]) * v ** 2.2
        w = np.clip((u - u1) / (1.0 - u1), 0.0, 1.0)
        neck = _neck_ring(p, Z_THROAT + (Z_NECK_BOTTOM - Z_THROAT) * w)
        out[below] = np.where((u <= u1)[:, None], under, neck)
    return out


def hairline(phi):
    """Height of the hairline around the head (phi = 0 at the front)."""
    a = np.abs(np.degrees(np.angle(np.exp(1j * np.asarray(phi)))))
    return np.interp(a, [0, 25, 45, 62, 75, 88, 100, 130, 180], [0.083, 0.080, 0.070, 0.056, 0.040, 0.028,
                                                              0.030, -0.030, -0.062])


def hair_weight(p: np.ndarray) -> np.ndarray:
    """1 on the scalp, 0 on the skin, a short ramp at the hairline (for the hair's volume)."""
    phi = np.arctan2(p[:, 0], -p[:, 1])
    return sm((p[:, 2] - hairline(phi)) / 0.010) * (p[:, 2] > Z_CHIN + 0.02)


def front_points(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Skin points of the skull's front at the given (x, z) (searched along each height's ring)."""
    phi = np.linspace(-1.3, 1.3, 2601)
    out = np.empty((len(x), 3))
    for i, (xi, zi) in enumerate(zip(x, z)):
        ring = skull(phi, np.full_like(phi, np.arcsin(zi / Z_TOP)))
        out[i] = [xi, np.interp(xi, ring[:, 0], ring[:, 1]), zi]
    return out
