"""Geometry and simulation in full float32 on every backend. A GPU computes a float32 matmul in
TF32 by default (a 10-bit mantissa); the CPU here never does, so these tests read the traced
programs: every matrix product of the keypoints, the primitives' frames and covariances and the
MJX judge's rollout carries an explicit precision, HIGHEST where this project sets it."""
from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from jax.extend import core

import mango_jax as mj
from mango_jax import fields, sim
from mango_jax.gaussians import raster
from mango_jax.hands import handmodel, kinematics
from mango_jax.sim import mjx_batch

HIGHEST = (jax.lax.Precision.HIGHEST, jax.lax.Precision.HIGHEST)


def _precisions(jaxpr) -> list:
    """The precision of every dot_general in a (closed) jaxpr, its sub-jaxprs included."""
    out = []
    for e in getattr(jaxpr, "jaxpr", jaxpr).eqns:
        if e.primitive.name == "dot_general":
            out.append(e.params["precision"])
        for v in e.params.values():
            for x in (v if isinstance(v, (tuple, list)) else (v,)):
                if isinstance(x, (core.Jaxpr, core.ClosedJaxpr)):
                    out += _precisions(x)
    return out


def test_keypoints_covariances_and_primitive_frames_are_full_float32():
    hm = handmodel.hand_model("barrett")
    kp = _precisions(jax.make_jaxpr(lambda q: handmodel.keypoints(hm, q))(jnp.zeros(hm.model.nq)))
    assert len(kp) > 10 and all(p == HIGHEST for p in kp)     # MJX's FK products and ours
    prims = mj.load_primitives("ycb+mustard_bottle")
    pts = jnp.asarray(np.asarray(prims.mu[:4]) + 0.01, jnp.float32)
    assert _precisions(jax.make_jaxpr(lambda p: fields.local_coords(p, prims))(pts)) == [HIGHEST]
    # the reference arm of the fused-field benchmark keeps JAX's default
    assert _precisions(jax.make_jaxpr(lambda p: fields.local_coords(p, prims, None))(pts)) == [None]
    cov = _precisions(jax.make_jaxpr(raster.covariance)(jnp.ones((4, 4)), jnp.ones((4, 3))))
    assert cov and all(p == HIGHEST for p in cov)
    xpos, xmat = kinematics.fk(hm.model, jnp.zeros(hm.model.nq))
    body = jnp.asarray([1, 2])
    got = kinematics.world_points(xpos, xmat, body, jnp.ones((2, 3)))
    want = np.asarray(xpos)[[1, 2]] + np.einsum("kij,kj->ki", np.asarray(xmat, np.float64)[[1, 2]], np.ones((2, 3)))
    np.testing.assert_allclose(got, want, atol=1e-6)


def test_mjx_rollout_has_no_product_at_the_default_precision():
    """Every product of the judge's rollout is HIGHEST, except where MJX sets its own (HIGH in
    its convex collider)."""
    sc = sim.make_scene("barrett", "contactdb+cube_medium")
    mx = sc.mjx_model
    dt = mx.qpos0.dtype
    q, u = jnp.zeros((1, mx.nq), dt), jnp.zeros((1, mx.nu), dt)
    jp = jax.make_jaxpr(functools.partial(mjx_batch.rollout, **mjx_batch._static(sc)))(
        mx, mjx_batch._push_force(sc, dt), jnp.asarray(4, jnp.int32), q, u, q)
    ps = _precisions(jp)
    assert len(ps) > 100 and None not in ps
    assert sum(p == HIGHEST for p in ps) > len(ps) // 2
