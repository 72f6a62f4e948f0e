"""Interaction fields between hand keypoints and object primitives (paper Sec. III-E, Eq. 6).

The field is the N x G matrix of Mahalanobis distances M_ij = |diag(1/sigma_j) R_j^T (p_i - mu_j)|
between keypoint i and primitive j. The same function gives the training targets M* (at the
grasp), the realisation's current field M(q), and, with ``kind="euclidean"``, the ablation's
Euclidean field |p_i - mu_j| (metres). Everything here is pure and jit/vmap friendly.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from mango_jax.rotations import PRECISION

KINDS = ("mahalanobis", "euclidean")


@struct.dataclass
class PrimitiveSet:
    """An object's G primitives on the device (one object; vmap adds a batch axis).

    mu [G,3] centres (m, object frame); rot [G,3,3] orientations, column 0 the outward normal
    axis; sigma [G,3] standard deviations along rot's columns (m, thinnest first); normal [G,3]
    unit outward normals.
    """
    mu: jax.Array
    rot: jax.Array
    sigma: jax.Array
    normal: jax.Array

    @property
    def n(self) -> int:
        return self.mu.shape[-2]


def quat_wxyz_to_mat(q: np.ndarray) -> np.ndarray:
    """Unit quaternions [..., 4] (w, x, y, z) -> rotation matrices [..., 3, 3] (host side)."""
    q = np.asarray(q, np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def primitive_set(prims, label: str = "primitives", expect_g: int | None = None) -> PrimitiveSet:
    """Host ``gaussians.Primitives`` (means, quats wxyz, scales, normals) -> PrimitiveSet float32.

    Raises ValueError naming ``label`` on a wrong G, wrong shapes or non-finite values.
    """
    mu = np.asarray(prims.means, np.float32)
    g = mu.shape[0] if mu.ndim == 2 else -1
    want = {"means": (g, 3), "quats": (g, 4), "scales": (g, 3), "normals": (g, 3)}
    for field, shape in want.items():
        a = np.asarray(getattr(prims, field))
        if a.shape != shape:
            raise ValueError(f"{label}.{field}: expected shape {shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{label}.{field} contains NaN or inf; refit the object "
                             "(python -m mango_jax gaussians fit)")
    if expect_g is not None and g != expect_g:
        raise ValueError(f"{label}: {g} primitives, but the model was built for G={expect_g}; "
                         f"fit G={expect_g} primitives (gaussians fit --config.select.budget={expect_g})")
    if np.any(np.asarray(prims.scales) <= 0):
        raise ValueError(f"{label}.scales must be > 0")
    return PrimitiveSet(mu=jnp.asarray(mu), rot=jnp.asarray(quat_wxyz_to_mat(prims.quats), jnp.float32),
                        sigma=jnp.asarray(prims.scales, jnp.float32),
                        normal=jnp.asarray(prims.normals, jnp.float32))


def with_sigma_floor(prims: PrimitiveSet, floor: float) -> PrimitiveSet:
    """``prims`` with every standard deviation raised to at least ``floor`` (m; 0 = unchanged).

    A thickness floor for the field: splatting fits plates a fraction of a millimetre thick, so
    along the normal M grows by one per 0.3 mm of offset; the floor bounds that steepness while
    keeping the centres, orientations and normals. The release records it (``data.sigma_floor``)
    and ``synthesize`` applies it, so training targets and realisation read the same primitives.
    """
    if not (np.isfinite(floor) and floor >= 0):
        raise ValueError(f"sigma floor {floor!r} must be a finite number of metres >= 0 (0 = off)")
    if not floor:
        return prims
    return prims.replace(sigma=jnp.maximum(prims.sigma, jnp.asarray(floor, prims.sigma.dtype)))


def stack(sets: list[PrimitiveSet]) -> PrimitiveSet:
    """[PrimitiveSet] of one G -> one PrimitiveSet with a leading object axis [O, G, ...]."""
    return jax.tree_util.tree_map(lambda *a: jnp.stack(a), *sets)


def local_coords(points: jax.Array, prims: PrimitiveSet, precision: str | None = PRECISION) -> jax.Array:
    """R_j^T (p_i - mu_j): points [N,3] -> [N,G,3] in each primitive's frame (m).

    precision: of the einsum; None is JAX's default, TF32 on a recent GPU (rotations.PRECISION).
    """
    d = points[:, None, :] - prims.mu[None]
    return jnp.einsum("gji,ngj->ngi", prims.rot, d, precision=precision)


def field(points: jax.Array, prims: PrimitiveSet, kind: str = "mahalanobis",
          eps: float = 1e-12) -> jax.Array:
    """Field between keypoints and primitives: points [N,3] -> M [N,G] (>= 0).

    mahalanobis: |R_j^T (p_i - mu_j) / sigma_j| (in sigma units); euclidean: |p_i - mu_j| (m).
    ``eps`` inside the square root keeps the gradient finite at M = 0.
    """
    # Written out over the three axes: elementwise [N, G] terms, which XLA fuses into one pass.
    # local_coords' einsum runs as a batched matmul and materialises [N, G, 3] arrays in the
    # forward and the backward pass; this form is the same arithmetic, 3x faster for the value
    # and gradient on a CPU (RESULTS.md, "The fused field").
    d = [points[:, None, j] - prims.mu[None, :, j] for j in range(3)]          # 3 x [N, G]
    if kind == "mahalanobis":
        w = prims.rot / prims.sigma[:, None, :]          # [G, 3, 3]: column k of R_j over sigma_jk
        m2 = sum(jnp.square(d[0] * w[None, :, 0, k] + d[1] * w[None, :, 1, k] + d[2] * w[None, :, 2, k])
                 for k in range(3))
    elif kind == "euclidean":
        m2 = sum(jnp.square(x) for x in d)
    else:
        raise ValueError(f"unknown field kind {kind!r}; valid: {KINDS}")
    return jnp.sqrt(m2 + eps)


def normal_offsets(points: jax.Array, prims: PrimitiveSet, m: jax.Array) -> jax.Array:
    """s_i = (p_i - mu_j*)^T n_j* with j*(i) = argmin_j M_ij: points [N,3], M [N,G] -> [N] (m).

    Negative s_i means keypoint i lies behind its nearest primitive's face (inside the object).
    """
    j = jnp.argmin(m, axis=-1)
    return jnp.sum((points - prims.mu[j]) * prims.normal[j], axis=-1)


def log_l1(pred: jax.Array, target: jax.Array, weights: jax.Array) -> jax.Array:
    """(1/NG) sum_ij w_i |log1p(pred_ij) - log1p(target_ij)|: [..., N, G], w [..., N] -> [...]."""
    d = jnp.abs(jnp.log1p(pred) - jnp.log1p(target))
    return jnp.mean(weights[..., :, None] * d, axis=(-2, -1))
