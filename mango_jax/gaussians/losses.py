"""Losses of the four-stage fit (paper Sec. III-C). Pure jnp functions of one view or of G primitives."""
from __future__ import annotations

import jax
import jax.numpy as jnp


def _gauss_kernel(size: int, sigma: float = 1.5) -> jax.Array:
    x = jnp.arange(size, dtype=jnp.float32) - (size - 1) / 2.0
    k = jnp.exp(-0.5 * (x / sigma) ** 2)
    return k / jnp.sum(k)


def _band(n: int, k: jax.Array) -> jax.Array:
    """[n - len(k) + 1, n] matrix whose rows apply the 1D filter k ('valid' correlation)."""
    m = n - k.shape[0] + 1
    rows = jnp.arange(m)[:, None]
    cols = jnp.arange(n)[None, :]
    off = cols - rows
    return jnp.where((off >= 0) & (off < k.shape[0]), k[jnp.clip(off, 0, k.shape[0] - 1)], 0.0)


def _blur(img: jax.Array, k: jax.Array) -> jax.Array:
    """Separable 'valid' Gaussian filter of img [H, W, 3], as two banded matmuls (XLA's CPU
    convolution is ~20x slower at these sizes)."""
    bh = _band(img.shape[0], k)
    bw = _band(img.shape[1], k)
    return jnp.einsum("ih,hwc,jw->ijc", bh, img, bw)


def ssim(a: jax.Array, b: jax.Array, window: int = 11) -> jax.Array:
    """Mean SSIM of two images [H, W, 3] in [0, 1] (Gaussian window, sigma 1.5; as in 3DGS)."""
    k = _gauss_kernel(window)
    c1, c2 = 0.01 ** 2, 0.03 ** 2
    mu_a, mu_b = _blur(a, k), _blur(b, k)
    s_aa = _blur(a * a, k) - mu_a ** 2
    s_bb = _blur(b * b, k) - mu_b ** 2
    s_ab = _blur(a * b, k) - mu_a * mu_b
    num = (2 * mu_a * mu_b + c1) * (2 * s_ab + c2)
    den = (mu_a ** 2 + mu_b ** 2 + c1) * (s_aa + s_bb + c2)
    return jnp.mean(num / den)


def photo_loss(pred: jax.Array, target: jax.Array, weight: jax.Array, lambda_c: float = 0.8,
               lambda_s: float = 0.2, window: int = 11) -> jax.Array:
    """L_photo = lambda_c * mean(W * |C - C_gt|) + lambda_s * (1 - SSIM) / 2.

    pred, target [H, W, 3]; weight [H, W] (raycast.depth_weight). The L1 norm is a per-pixel mean,
    as in 3DGS, so that the loss does not scale with resolution.
    """
    l1 = jnp.mean(weight[..., None] * jnp.abs(pred - target))
    dssim = 0.5 * (1.0 - ssim(pred, target, window))
    return lambda_c * l1 + lambda_s * dssim


def sorted_axes(quats: jax.Array, scales: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Scales sorted ascending [G, 3] and the matching rotation columns [G, 3, 3] (axis k = [..., k])."""
    from mango_jax.gaussians.raster import quat_to_rotmat
    order = jnp.argsort(scales, axis=-1)
    s = jnp.take_along_axis(scales, order, axis=-1)
    r = quat_to_rotmat(quats)
    r = jnp.take_along_axis(r, order[:, None, :], axis=-1)
    return s, r


def surface_loss(means: jax.Array, closest: jax.Array) -> jax.Array:
    """L_surf = sum_j ||mu_j - x_j||^2 (m^2). means, closest [G, 3]."""
    return jnp.sum((means - closest) ** 2)


def normal_loss(short_axis: jax.Array, mesh_normal: jax.Array) -> jax.Array:
    """L_norm = sum_j (1 - |n^s_j . n^m_j|). short_axis, mesh_normal [G, 3] unit vectors."""
    return jnp.sum(1.0 - jnp.abs(jnp.sum(short_axis * mesh_normal, -1)))


def plate_loss(sorted_scales: jax.Array, tau_l: float, tau_h: float, tau_f: float) -> jax.Array:
    """L_plate = sum_j [s1 - tau_h]_+ + [tau_l - s1]_+ + sum_{k=2,3} [tau_f - s_k]_+ (metres).
    sorted_scales [G, 3] ascending."""
    s1 = sorted_scales[:, 0]
    hinge = jax.nn.relu
    return jnp.sum(hinge(s1 - tau_h) + hinge(tau_l - s1) + jnp.sum(hinge(tau_f - sorted_scales[:, 1:]), -1))
