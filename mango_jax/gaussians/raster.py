"""Differentiable Gaussian rasteriser in JAX (EWA projection, depth ordering, alpha compositing).

Two paths with the same maths:
  * ``render`` (fast): the image is cut into tiles; each tile keeps its ``k`` nearest overlapping
    Gaussians (``lax.top_k`` on negative depth, so they come out front to back) and composites them.
    Cost is H*W*k per view, independent of the Gaussian count.
  * ``render_dense`` (reference): every pixel composites every Gaussian, sorted by depth. O(H*W*G);
    used by the tests to check the tiled path.
Both are pure functions of arrays; shapes are static, so they jit and vmap (over views or objects).
Quaternions are wxyz and need not be normalised. Compositing follows 3DGS: alpha = o * exp(-d^T S^-1 d / 2)
clipped at 0.99, front-to-back transmittance, per-Gaussian view-independent colour (degree-0 SH).
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from mango_jax.rotations import PRECISION

BLUR = 0.3  # pixels^2 added to every 2D covariance (3DGS anti-aliasing low-pass)
ALPHA_MAX = 0.99


def quat_to_rotmat(q: jax.Array) -> jax.Array:
    """[..., 4] wxyz quaternion (any norm) -> [..., 3, 3] rotation matrix."""
    q = q / jnp.sqrt(jnp.sum(q * q, axis=-1, keepdims=True) + 1e-12)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return jnp.stack([
        jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        jnp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        jnp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def covariance(quats: jax.Array, scales: jax.Array) -> jax.Array:
    """quats [G, 4] wxyz, scales [G, 3] (std devs, m) -> covariances [G, 3, 3] = R diag(s^2) R^T."""
    r = quat_to_rotmat(quats)
    # full float32: in TF32 a plate's normal variance (0.3 mm)^2 is lost against the in-plane ~(5 mm)^2
    return jnp.einsum("gij,gj,gkj->gik", r, scales * scales, r, precision=PRECISION)


class Projected(NamedTuple):
    """Gaussians in one view. means2d [G, 2] pixels; conic [G, 3] (a, b, c) of the inverse 2D
    covariance [[a, b], [b, c]]; radius [G] 3-sigma pixels; depth [G] camera z (m); visible [G] bool."""
    means2d: jax.Array
    conic: jax.Array
    radius: jax.Array
    depth: jax.Array
    visible: jax.Array


def project(means, quats, scales, rot, trans, focal, centre, height: int, width: int,
            near: float = 1e-3) -> Projected:
    """EWA projection of 3D Gaussians into one pinhole view.

    means [G, 3] world (m); quats [G, 4] wxyz; scales [G, 3] (m); rot [3, 3], trans [3] world->camera;
    focal scalar (pixels); centre [2] (pixels).
    """
    p = means @ rot.T + trans
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    in_front = z > near
    zs = jnp.where(in_front, z, 1.0)  # safe divisor; culled anyway
    # Clamp the Jacobian's evaluation point just outside the frustum (3DGS) to keep it bounded.
    lim_x = 1.3 * 0.5 * width / focal
    lim_y = 1.3 * 0.5 * height / focal
    tx = jnp.clip(x / zs, -lim_x, lim_x)
    ty = jnp.clip(y / zs, -lim_y, lim_y)
    zero = jnp.zeros_like(zs)
    jac = jnp.stack([jnp.stack([focal / zs, zero, -focal * tx / zs], -1),
                     jnp.stack([zero, focal / zs, -focal * ty / zs], -1)], -2)  # [G, 2, 3]
    cov_cam = rot @ covariance(quats, scales) @ rot.T
    cov2d = jac @ cov_cam @ jnp.swapaxes(jac, -1, -2)
    a = cov2d[:, 0, 0] + BLUR
    b = cov2d[:, 0, 1]
    c = cov2d[:, 1, 1] + BLUR
    det = jnp.maximum(a * c - b * b, 1e-12)
    conic = jnp.stack([c / det, -b / det, a / det], -1)
    mid = 0.5 * (a + c)
    lam = mid + jnp.sqrt(jnp.maximum(mid * mid - det, 1e-12))
    radius = 3.0 * jnp.sqrt(lam)
    means2d = jnp.stack([focal * x / zs + centre[0], focal * y / zs + centre[1]], -1)
    on_screen = ((means2d[:, 0] + radius > 0) & (means2d[:, 0] - radius < width)
                 & (means2d[:, 1] + radius > 0) & (means2d[:, 1] - radius < height))
    return Projected(means2d, conic, radius, z, in_front & on_screen)


def _composite(pix, means2d, conic, opacity, color, depth, valid, background):
    """Front-to-back compositing of k sorted Gaussians at P pixels.

    pix [P, 2]; means2d [k, 2]; conic [k, 3]; opacity [k]; color [k, 3]; depth [k]; valid [k] bool.
    Returns rgb [P, 3], alpha [P], depth [P] (alpha-weighted, not normalised).
    """
    d = pix[:, None, :] - means2d[None, :, :]
    power = (-0.5 * (conic[None, :, 0] * d[..., 0] ** 2 + conic[None, :, 2] * d[..., 1] ** 2)
             - conic[None, :, 1] * d[..., 0] * d[..., 1])
    alpha = jnp.minimum(ALPHA_MAX, opacity[None, :] * jnp.exp(jnp.minimum(power, 0.0)))
    alpha = jnp.where(valid[None, :], alpha, 0.0)
    log_t = jnp.log1p(-alpha)
    trans = jnp.exp(jnp.cumsum(log_t, axis=1) - log_t)  # exclusive transmittance
    w = alpha * trans
    acc = jnp.sum(w, axis=1)
    rgb = w @ color + (1.0 - acc)[:, None] * background
    return rgb, acc, w @ depth


class Render(NamedTuple):
    """rgb [H, W, 3]; alpha [H, W] accumulated opacity; depth [H, W] alpha-weighted depth (m);
    radius [G] and visible [G] from the projection (for densification statistics)."""
    rgb: jax.Array
    alpha: jax.Array
    depth: jax.Array
    radius: jax.Array
    visible: jax.Array


def _pixel_grid(y0, x0, th, tw):
    v, u = jnp.meshgrid(jnp.arange(th) + 0.5, jnp.arange(tw) + 0.5, indexing="ij")
    return jnp.stack([u.reshape(-1) + x0, v.reshape(-1) + y0], -1)


def render(means, quats, scales, opacity, color, active, rot, trans, focal, centre, *,
           height: int, width: int, tile: int = 16, k: int = 64, background=0.0,
           offset2d=None) -> Render:
    """Tiled render of G Gaussians into one H x W view.

    means [G, 3]; quats [G, 4] wxyz; scales [G, 3] (m); opacity [G] in (0, 1); color [G, 3];
    active [G] bool (inactive slots of a fixed-capacity set are skipped); camera as in ``project``.
    offset2d: optional [G, 2] pixels added to the projected means (zeros; its gradient is the
    image-space positional gradient that drives densification).
    Each tile composites at most its k nearest overlapping Gaussians; H and W must be multiples of tile.
    """
    if height % tile or width % tile:
        raise ValueError(f"image {height}x{width} is not a multiple of tile={tile}; pick a tile that divides both")
    g = means.shape[0]
    k = min(k, g)
    proj = project(means, quats, scales, rot, trans, focal, centre, height, width)
    m2d = proj.means2d if offset2d is None else proj.means2d + offset2d
    live = proj.visible & active
    ny, nx = height // tile, width // tile
    y0 = (jnp.arange(ny) * tile).astype(jnp.float32)
    x0 = (jnp.arange(nx) * tile).astype(jnp.float32)
    ty0 = jnp.repeat(y0, nx)
    tx0 = jnp.tile(x0, ny)  # [T] tile origins, row-major
    r = proj.radius
    overlap = (live[None, :]
               & (m2d[None, :, 0] + r[None] >= tx0[:, None]) & (m2d[None, :, 0] - r[None] <= tx0[:, None] + tile)
               & (m2d[None, :, 1] + r[None] >= ty0[:, None]) & (m2d[None, :, 1] - r[None] <= ty0[:, None] + tile))
    score = jnp.where(overlap, -proj.depth[None, :], -jnp.inf)
    top, idx = jax.lax.top_k(score, k)  # [T, k], nearest first
    valid = jnp.isfinite(top)
    pix = jax.vmap(lambda a, b: _pixel_grid(a, b, tile, tile))(ty0, tx0)  # [T, P, 2]
    bg = jnp.broadcast_to(jnp.asarray(background, jnp.float32), (3,))
    rgb, acc, dep = jax.vmap(_composite, in_axes=(0, 0, 0, 0, 0, 0, 0, None))(
        pix, m2d[idx], proj.conic[idx], opacity[idx], color[idx], proj.depth[idx], valid, bg)

    def untile(x):  # [T, tile*tile, ...] -> [H, W, ...]
        x = x.reshape((ny, nx, tile, tile) + x.shape[2:])
        x = jnp.swapaxes(x, 1, 2)
        return x.reshape((height, width) + x.shape[4:])

    return Render(untile(rgb), untile(acc), untile(dep), r, live)


def render_dense(means, quats, scales, opacity, color, active, rot, trans, focal, centre, *,
                 height: int, width: int, background=0.0, offset2d=None) -> Render:
    """Reference render: every pixel composites all G Gaussians in depth order. Same arguments as
    ``render`` (no tiling, no k cap). Memory O(H*W*G): small images only."""
    proj = project(means, quats, scales, rot, trans, focal, centre, height, width)
    m2d = proj.means2d if offset2d is None else proj.means2d + offset2d
    live = proj.visible & active
    order = jnp.argsort(jnp.where(live, proj.depth, jnp.inf))
    pix = _pixel_grid(0.0, 0.0, height, width)
    bg = jnp.broadcast_to(jnp.asarray(background, jnp.float32), (3,))
    rgb, acc, dep = _composite(pix, m2d[order], proj.conic[order], opacity[order], color[order],
                               proj.depth[order], live[order], bg)
    return Render(rgb.reshape(height, width, 3), acc.reshape(height, width),
                  dep.reshape(height, width), proj.radius, live)
