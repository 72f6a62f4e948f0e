"""Grasp realisation (paper Sec. III-F): the hand configuration whose field matches a target field.

From a pre-grasp q0 (:func:`mango_jax.hands.handmodel.initial_q`) and a target field M^ [N, G]
(the network's prediction, or the ground truth M* for the oracle), minimise over q [Q]::

    L(q) = lambda_guide * L_guide + lambda_pen * L_pen + lambda_self * L_self

* ``L_guide = (1/NG) sum_ij w_i [log1p M_ij(q) - log1p M^_ij]_+``: one-sided, only a field larger
  than the target is penalised (w_i the hand's contact weights w_i^e).
* ``L_pen = TopKSum_i (m - s_i)_+``: s_i the signed normal offset of keypoint i to its nearest
  primitive (negative = behind the plate's face), m = -1 mm, K = 20. The paper picks the
  Mahalanobis-nearest; the default here is the nearest centre (``RealiseConfig.pen_nearest``
  says why).
* ``L_self = TopKSum_i max_{j: d(l_i, l_j) > 1} (eps - |p_i - p_j|)_+``: keypoints on links that
  are not the same or adjacent in the kinematic tree keep eps = 1 cm apart, K = 20.

The optimiser is Adam on q (a per-coordinate step of about ``lr`` rad for the wrist rotation and
joints, ``lr_trans`` m for the wrist translation, cosine-decayed to ``lr_final`` of itself), one
``lax.scan`` over ``steps``; after each step q is projected onto the feasible set
(:func:`mango_jax.hands.handmodel.project_q`: joints inside their limits, mimic followers set from
their leaders, a leader confined to where its followers stay inside theirs; the wrist is free). One
setting for every hand; nothing here depends on a hand's name.

Optional, off by default (``RealiseConfig.target_steps``): a targets stage first reads each
keypoint's position back from its row of M^ (:func:`keypoint_targets`) and moves the hand there by
inverse kinematics, so that the energy above starts near the grasp the field describes.

Everything is pure and jittable: the hand (a :class:`~mango_jax.hands.handmodel.HandModel`
pytree), the object's primitives and the target field are arguments, so one compilation per hand
serves every object of G primitives. :func:`realise` is one grasp (vmap it); :func:`realise_batch`
is the jitted batch.
"""
from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp

from mango_jax import fields
from mango_jax.hands import handmodel
from mango_jax.fields import PrimitiveSet
from mango_jax.hands.handmodel import HandModel


# the residual forms of keypoint_targets (RealiseConfig.target_residual)
RESIDUALS = ("both", "log", "relative")


@dataclasses.dataclass(frozen=True)
class RealiseConfig:
    """One setting for every hand. Lengths in metres, angles in radians.

    The loss weights and margins are the paper's; steps and the optimiser's settings were chosen
    by the oracle on validation grasps of train objects (experiments/results/realise_oracle.md).
    """
    steps: int = 200
    lr: float = 0.1               # Adam step (rad) of the wrist rotation and the joints
    lr_trans: float = 0.02        # Adam step (m) of the wrist translation
    lr_final: float = 0.05        # cosine decay of both steps to this fraction at the last step
    b1: float = 0.9
    b2: float = 0.999
    lambda_guide: float = 50.0
    lambda_pen: float = 60.0
    lambda_self: float = 10.0
    pen_margin: float = -0.001    # m
    pen_k: int = 20
    self_eps: float = 0.01        # m
    self_k: int = 20
    field: str = "mahalanobis"    # guidance field: mahalanobis | euclidean (ablation Q4)
    # Which primitive s_i is measured to. "mahalanobis" is the paper's j* = argmin_j M_ij; with
    # this project's thin plates (normal sigma ~0.2 mm, 25x thinner than wide) the
    # Mahalanobis-nearest plate of a keypoint off the surface is whichever plate's *plane* passes
    # near it, often several cm away: at the true grasps ~75 of 256 keypoints sit > 1 mm "behind"
    # such a plate, L_pen is never near 0 and the oracle pushes the hand off the object (0-2%
    # success, 48 grasps per hand). "euclidean" (the plate with the nearest centre) is the default: chosen by the
    # oracle on validation grasps (experiments/results/realise_oracle.md). A deviation from the
    # paper's text.
    pen_nearest: str = "euclidean"
    # Starts per grasp in ``mango_jax.synthesize``: each grasp is realised from this many
    # (q0, z) draws and the one of lowest final energy is kept (``best_of``; no simulation). 1 is
    # the paper's single start; realise() itself always runs one.
    restarts: int = 1
    # Targets stage (off by default; not in the paper): before the energy above, read each
    # keypoint's position back from its row of M^ (``keypoint_targets``: the field of a point
    # pins it down, as trilateration does) and run ``target_steps`` Adam steps of inverse
    # kinematics towards those points (weights w_i, lowered where the fit's misfit says the field
    # does not pin a point down). The one-sided, anisotropic guidance hardly
    # carries the hand around the object from a far start; point targets do
    # (experiments/results/realise_oracle.md, "Targets stage").
    target_steps: int = 0
    target_lr: float = 0.1        # its Adam steps (rad, m), cosine-decayed like the energy's
    target_lr_trans: float = 0.02
    # With the targets stage, the energy stage's objective also gets lambda_target * the weighted
    # RMS distance (m) to the targets, which keeps it near the grasp the targets describe (the
    # energy alone drifts off: its L_pen is not near 0 even at a true grasp).
    lambda_target: float = 0.0
    target_lm_steps: int = 10     # Levenberg-Marquardt iterations per keypoint
    target_starts: int = 1        # LM starts per keypoint: the centres of its smallest M^_ij
    # the fit's residual forms (RESIDUALS): "log" alone suffices on primitives with a sigma floor
    # (the v3 release's 8 mm), "relative" on the thin plates as fitted; "both" is either, at twice
    # the fit's cost
    target_residual: str = "both"

    def validate(self) -> None:
        for name in ("field", "pen_nearest"):
            if getattr(self, name) not in fields.KINDS:
                raise ValueError(f"RealiseConfig.{name}={getattr(self, name)!r}; valid: {fields.KINDS}")
        if self.steps < 0 or self.pen_k < 1 or self.self_k < 1 or self.restarts < 1:
            raise ValueError("RealiseConfig: steps must be >= 0 and pen_k, self_k, restarts >= 1")
        if (self.target_steps < 0 or self.target_lm_steps < 1 or self.target_starts < 1
                or self.lambda_target < 0):
            raise ValueError("RealiseConfig: target_steps and lambda_target must be >= 0, "
                             "target_lm_steps and target_starts >= 1")
        if self.target_residual not in RESIDUALS:
            raise ValueError(f"RealiseConfig.target_residual={self.target_residual!r}; valid: {RESIDUALS}")
        if not (min(self.lr, self.lr_trans, self.target_lr, self.target_lr_trans) > 0
                and 0 <= self.lr_final <= 1):
            raise ValueError("RealiseConfig: lr, lr_trans, target_lr, target_lr_trans must be > 0 "
                             "and lr_final in [0, 1]")


def _top_k_sum(x: jax.Array, k: int) -> jax.Array:
    """Sum of the k largest entries of x [N] (all of them when k >= N) -> []."""
    return jnp.sum(jax.lax.top_k(x, min(k, x.shape[-1]))[0], axis=-1)


def guide_loss(m: jax.Array, m_hat: jax.Array, w: jax.Array) -> jax.Array:
    """L_guide = (1/NG) sum_ij w_i [log1p M_ij - log1p M^_ij]_+ : m, m_hat [N, G], w [N] -> []."""
    d = jax.nn.relu(jnp.log1p(m) - jnp.log1p(m_hat))
    return jnp.mean(w[:, None] * d)


def normal_offsets(points: jax.Array, prims: PrimitiveSet, m: jax.Array | None = None) -> jax.Array:
    """s_i [N] (m): signed offset of points [N, 3] along the normal of their Mahalanobis-nearest
    primitive (``m`` [N, G] the Mahalanobis field at points, computed if None)."""
    m = fields.field(points, prims, "mahalanobis") if m is None else m
    return fields.normal_offsets(points, prims, m)


def pen_loss(points: jax.Array, prims: PrimitiveSet, m: jax.Array, margin: float = -0.001,
             k: int = 20) -> jax.Array:
    """L_pen = TopKSum_{i,k} (margin - s_i)_+ : points [N, 3], prims [G], m [N, G] the
    Mahalanobis field at points (picks each keypoint's nearest primitive) -> [] (m)."""
    s = fields.normal_offsets(points, prims, m)
    return _top_k_sum(jax.nn.relu(margin - s), k)


def pair_distances(points: jax.Array) -> jax.Array:
    """|p_i - p_j| [N, N] of points [N, 3], with a finite gradient at 0."""
    d = points[:, None, :] - points[None, :, :]
    return jnp.sqrt(jnp.sum(d * d, axis=-1) + 1e-12)


def self_loss(points: jax.Array, link_dist: jax.Array, eps: float = 0.01, k: int = 20) -> jax.Array:
    """L_self = TopKSum_{i,k} max_{j: link_dist_ij > 1} (eps - |p_i - p_j|)_+ :
    points [N, 3], link_dist [N, N] kinematic-tree distance of the keypoints' links -> [] (m)."""
    v = jnp.where(link_dist > 1, jax.nn.relu(eps - pair_distances(points)), 0.0)
    return _top_k_sum(jnp.max(v, axis=-1), k)


def loss_terms(hm: HandModel, prims: PrimitiveSet, m_hat: jax.Array, q: jax.Array,
               cfg: RealiseConfig = RealiseConfig()) -> dict:
    """The realisation energy at q [Q]: dict of [] arrays loss, guide, pen, self (unweighted
    terms; loss is their weighted sum) and depth (m, max over keypoints of -s_i: how far the
    deepest keypoint lies behind its nearest plate; negative when all are outside).
    m_hat [N, G] is the target field (kind cfg.field)."""
    p = handmodel.keypoints(hm, q)
    fs = {k: fields.field(p, prims, k) for k in {cfg.field, cfg.pen_nearest}}
    mg = fs[cfg.field]
    s = fields.normal_offsets(p, prims, fs[cfg.pen_nearest])
    g = guide_loss(mg, m_hat, hm.weights)
    pen = _top_k_sum(jax.nn.relu(cfg.pen_margin - s), cfg.pen_k)
    slf = self_loss(p, hm.link_dist, cfg.self_eps, cfg.self_k)
    loss = cfg.lambda_guide * g + cfg.lambda_pen * pen + cfg.lambda_self * slf
    return dict(loss=loss, guide=g, pen=pen, self=slf, depth=jnp.max(-s))


def keypoint_targets(m_hat: jax.Array, prims: PrimitiveSet, kind: str = "mahalanobis",
                     steps: int = 10, starts: int = 1, residual: str = "both") -> tuple[jax.Array, jax.Array]:
    """Points whose field matches each row of a target field: m_hat [N, G] -> (t [N, 3] m,
    residual [N], the mean squared log1p misfit at t).

    Per keypoint i, Levenberg-Marquardt on the misfit of M_j(p) to M^_ij over the G primitives,
    from the centres of its ``starts`` smallest M^_ij, each start in the forms of the residual
    that ``residual`` names (one of RESIDUALS; "both": log1p M - log1p M^ and (M - M^) / (1 + M^)); the
    point of lowest log1p misfit is kept. A row of the true field pins its point down (G distances
    in known frames). The log form recovers it on thickened primitives (a sigma floor), the
    relative one on the fitted thin plates, where log1p M has a cusp at each plate's plane
    (tests/test_realise.py); one form costs half of both.
    """
    if residual not in RESIDUALS:
        raise ValueError(f"keypoint_targets: residual={residual!r}; valid: {RESIDUALS}")
    lm = jnp.log1p(m_hat)
    field = lambda p: fields.field(p[None], prims, kind)[0]                      # [3] -> [G]
    log_res = lambda p, row: jnp.log1p(field(p)) - row
    rel_res = lambda p, row: (field(p) - jnp.expm1(row)) / jnp.exp(row)

    def solve(res, p0, row):
        def step(p, _):
            # the Jacobian [G, 3] and the residual [G] of one forward-mode pass
            jac, r = jax.jacfwd(lambda x: (lambda v: (v, v))(res(x, row)), has_aux=True)(p)
            h = jac.T @ jac
            # damping relative to the curvature's scale; a step is kept only if it lowers the misfit
            dp = -jnp.linalg.solve(h + 1e-3 * (jnp.trace(h) / 3 + 1e-9) * jnp.eye(3), jac.T @ r)
            better = jnp.mean(jnp.square(res(p + dp, row))) < jnp.mean(jnp.square(r))
            return jnp.where(better, p + dp, p), None

        p, _ = jax.lax.scan(step, p0, None, length=steps)
        return p, jnp.mean(jnp.square(log_res(p, row)))

    def one(row, p0s):                                                           # [G], [C, 3]
        forms = dict(log=(log_res,), relative=(rel_res,)).get(residual, (log_res, rel_res))
        p, r = zip(*(jax.vmap(lambda p0: solve(res, p0, row))(p0s) for res in forms))
        p, r = jnp.concatenate(p), jnp.concatenate(r)                            # [F C, 3], [F C]: F forms
        k = jnp.argmin(r)
        return p[k], r[k]

    idx = jax.lax.top_k(-m_hat, starts)[1]                                        # [N, C]
    return jax.vmap(one)(lm, prims.mu[idx])


def _lr_scale(steps: int, lr_final: float, t: jax.Array) -> jax.Array:
    """Cosine decay from 1 at step 0 to lr_final at the last of ``steps``."""
    frac = t / max(steps - 1, 1)
    return lr_final + (1 - lr_final) * 0.5 * (1 + jnp.cos(jnp.pi * frac))


def _adam(loss_fn, q: jax.Array, steps: int, lr: float, lr_trans: float, cfg: RealiseConfig,
          project) -> tuple[jax.Array, jax.Array]:
    """``steps`` projected Adam steps on loss_fn(q) -> [] from a feasible q [Q]: (q, losses
    [steps], the loss before each step). Steps of lr rad (wrist rotation, joints) and lr_trans m
    (wrist translation), cosine-decayed to cfg.lr_final of themselves."""
    nq = q.shape[-1]
    step_size = jnp.concatenate([jnp.full((3,), lr_trans), jnp.full((nq - 3,), lr)])
    value_grad = jax.value_and_grad(loss_fn)

    def step(carry, t):
        q, mu, nu = carry
        loss, g = value_grad(q)
        g = jnp.where(jnp.isfinite(g), g, 0.0)
        mu = cfg.b1 * mu + (1 - cfg.b1) * g
        nu = cfg.b2 * nu + (1 - cfg.b2) * g * g
        tt = (t + 1).astype(jnp.float32)
        mhat, vhat = mu / (1 - cfg.b1 ** tt), nu / (1 - cfg.b2 ** tt)
        q = project(q - _lr_scale(steps, cfg.lr_final, t) * step_size * mhat / (jnp.sqrt(vhat) + 1e-12))
        return (q, mu, nu), loss

    zeros = jnp.zeros_like(q)
    (q, *_), losses = jax.lax.scan(step, (q, zeros, zeros), jnp.arange(steps))
    return q, losses


def realise(hm: HandModel, prims: PrimitiveSet, m_hat: jax.Array, q0: jax.Array,
            cfg: RealiseConfig = RealiseConfig()) -> tuple[jax.Array, dict]:
    """Realise one grasp: minimise the energy from q0 toward the target field.

    hm: the hand; prims: one object's G primitives; m_hat [N, G] target field (same kind as
    cfg.field); q0 [Q] start (projected onto the feasible set first).
    Returns (q [Q] feasible: joints within limits, mimic couplings exact; info: loss_terms at q
    plus loss0, the energy at the start of the energy stage, and loss_trace [steps], the energy
    before each step; with cfg.target_steps also target_rms, the weighted RMS distance (m) of the
    keypoints at q to their targets). Jittable with cfg static; vmap over
    grasps (and over objects: prims and m_hat take the batch axis).
    """
    cfg.validate()
    bounds = handmodel.feasible_bounds(hm)
    project = lambda q: handmodel.project_q(hm, q, bounds)
    q = project(jnp.asarray(q0, jnp.float32))
    extra, anchor = {}, (lambda q: 0.0)
    if cfg.target_steps > 0:
        t, resid = keypoint_targets(m_hat, prims, cfg.field, cfg.target_lm_steps, cfg.target_starts,
                                   cfg.target_residual)
        # points the field does not pin down (misfit well above the typical one) count less
        med = jnp.median(resid) + 1e-12
        w = hm.weights * med / (resid + med)
        w = w / jnp.sum(w)
        ik = lambda q: jnp.sum(w * jnp.sum(jnp.square(handmodel.keypoints(hm, q) - t), axis=-1))
        q, _ = _adam(ik, q, cfg.target_steps, cfg.target_lr, cfg.target_lr_trans, cfg, project)
        if cfg.lambda_target > 0:
            anchor = lambda q: cfg.lambda_target * jnp.sqrt(ik(q) + 1e-12)
    energy = lambda q: loss_terms(hm, prims, m_hat, q, cfg)["loss"] + anchor(q)
    q, losses = _adam(energy, q, cfg.steps, cfg.lr, cfg.lr_trans, cfg, project)
    if cfg.target_steps > 0:
        extra["target_rms"] = jnp.sqrt(ik(q))
    info = loss_terms(hm, prims, m_hat, q, cfg)
    info["loss0"] = (losses[0] if cfg.steps > 0 else info["loss"])
    info["loss_trace"] = losses
    info.update(extra)
    return q, info


@functools.partial(jax.jit, static_argnames=("cfg",))
def realise_batch(hm: HandModel, prims: PrimitiveSet, m_hat: jax.Array, q0: jax.Array,
                  cfg: RealiseConfig = RealiseConfig()) -> tuple[jax.Array, dict]:
    """Realise B grasps: m_hat [B, N, G], q0 [B, Q]; prims one object [G, ...] (shared by all
    grasps) or one per grasp [B, G, ...]. Returns (q [B, Q], info: dict of [B] entries and
    loss_trace [B, steps]). One compilation per (hand, B, G, shared or per-grasp prims, cfg)
    serves every object."""
    shared = prims.mu.ndim == 2
    fn = jax.vmap(lambda pr, m, q: realise(hm, pr, m, q, cfg), in_axes=(None if shared else 0, 0, 0))
    return fn(prims, m_hat, q0)


def best_of(q: jax.Array, info: dict) -> tuple[jax.Array, dict]:
    """Keep, per grasp, the restart with the lowest final energy: q [K, ..., Q] and info (each
    entry [K, ...]) from K realisations of the same targets from different q0 ->
    (q [..., Q], info [...]). The final energy picks the recovered grasps well (see
    experiments/results/realise_oracle.md); it uses no simulation."""
    k = jnp.argmin(info["loss"], axis=0)
    take = lambda a: jnp.take_along_axis(a, k.reshape((1,) + k.shape + (1,) * (a.ndim - 1 - k.ndim)),
                                         axis=0)[0]
    return take(q), {key: take(v) for key, v in info.items()}
