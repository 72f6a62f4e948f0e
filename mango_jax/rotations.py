"""Small rotation helpers for jitted code (the wrist hinges are intrinsic XYZ Euler angles), and the
matmul precision of every geometric product."""
from __future__ import annotations

import jax
import jax.numpy as jnp

# Geometry in full float32 on every backend. A GPU runs a float32 einsum in TF32 by default (a
# 10-bit mantissa): ~1e-3 of each offset, 25 um on a keypoint 5 cm from its body's origin, which
# is 0.1 sigma against a 0.3 mm plate. The networks keep the default.
PRECISION = "highest"


def rotation_between(a: jax.Array, b: jax.Array) -> jax.Array:
    """Rotation [3,3] taking unit a to unit b (any valid one when antiparallel)."""
    v = jnp.cross(a, b)
    c = jnp.dot(a, b)
    # Antiparallel: rotate by pi about an axis perpendicular to a.
    perp = jnp.where(jnp.abs(a[0]) < 0.9, jnp.array([1.0, 0, 0]), jnp.array([0, 1.0, 0]))
    perp = jnp.cross(a, perp)
    perp = perp / jnp.linalg.norm(perp)
    flip = 2 * jnp.outer(perp, perp) - jnp.eye(3)
    vx = skew(v)
    r = jnp.eye(3) + vx + vx @ vx / (1 + jnp.maximum(c, -1 + 1e-6))
    return jnp.where(c < -1 + 1e-6, flip, r)


def skew(v: jax.Array) -> jax.Array:
    """Cross-product matrix [3,3] of v [3]."""
    return jnp.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def axis_angle(axis_angle: jax.Array) -> jax.Array:
    """Rotation [3,3] of the rotation vector axis_angle [3] (Rodrigues)."""
    th = jnp.sqrt(jnp.sum(axis_angle ** 2) + 1e-18)
    k = skew(axis_angle / th)
    return jnp.eye(3) + jnp.sin(th) * k + (1 - jnp.cos(th)) * k @ k


def euler_xyz(r: jax.Array) -> jax.Array:
    """Intrinsic XYZ Euler angles [3] (the wrist hinges) of r = Rx(a) Ry(b) Rz(c) [3,3]."""
    return jnp.stack([jnp.arctan2(-r[1, 2], r[2, 2]), jnp.arcsin(jnp.clip(r[0, 2], -1.0, 1.0)),
                      jnp.arctan2(-r[0, 1], r[0, 0])])
