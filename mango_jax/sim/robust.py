"""Robust success (``benchmark.md`` 7): the nominal test and every variant of
:data:`mango_jax.sim.variants.ROBUST_VARIANTS`; a grasp is robust when it succeeds under all."""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from mango_jax import hands as hands_lib
from mango_jax import objects as objects_lib
from mango_jax.sim import variants as variants_lib
from mango_jax.sim.config import SimConfig, SimResult
from mango_jax.sim.controller import check_inputs, closing_directions_np
from mango_jax.sim.judge import empty_result, evaluate, resolve_backend
from mango_jax.sim.scene import Scene, make_scene


@dataclasses.dataclass(frozen=True)
class RobustResult:
    """Robust success of a batch of B grasps under V variants (``sim.variants``).

    nominal: the nominal test's SimResult (None when its labels were given, ``nominal_success``
    of :func:`evaluate_robust`); nominal_success [B] bool: its labels; variants: the V variant names; results: their
    SimResults (each over all B grasps; with ``prune`` only the nominal successes were run, with
    ``prune="cascade"`` only the grasps that held under the nominal and every earlier variant;
    the others read as failures); success [V, B] bool per variant; robust [B] = nominal success
    AND every variant's success; evaluated [V, B]: which grasps each variant actually ran;
    seconds: wall time of the nominal test, then of each variant (scene build + rollout).
    """
    nominal: SimResult | None
    nominal_success: np.ndarray
    variants: tuple
    results: tuple
    success: np.ndarray
    robust: np.ndarray
    evaluated: np.ndarray
    seconds: tuple = ()

    def summary(self) -> dict:
        n = int(len(self.robust))
        return dict(n=n, nominal=int(self.nominal_success.sum()), robust=int(self.robust.sum()),
                    robust_rate=float(self.robust.mean()),
                    per_variant={v: int(s.sum()) for v, s in zip(self.variants, self.success)})


def variant_scene(hand, obj, variant, cfg: SimConfig = SimConfig()) -> Scene:
    """The scene of one robust-success variant (``sim.variants.Variant``) of the nominal
    config ``cfg``."""
    return make_scene(hand, obj, variant.sim_config(cfg), **variant.scene_kwargs())


def _pruned_result(r: SimResult, keep: np.ndarray, B: int) -> SimResult:
    """A SimResult over B grasps from one over the grasps ``keep``; the others fail."""
    def full(x, fill):
        out = np.full((B,) + x.shape[1:], fill, x.dtype)
        out[keep] = x
        return out
    return SimResult(success=full(r.success, False), displacement=full(r.displacement, np.inf),
                     contact_count=full(r.contact_count, 0), penetration=full(r.penetration, np.nan),
                     diverged=full(r.diverged, False), directions=full(r.directions, 0),
                     backend=r.backend, com=None if r.com is None else full(r.com, np.nan))


def evaluate_robust(hand, obj, q, backend: str = "auto", variants=None,
                    cfg: SimConfig = SimConfig(), nthread: int | None = None,
                    prune: bool | str = False, nominal_success: np.ndarray | None = None) -> RobustResult:
    """Robust success (``benchmark.md`` 7): the nominal test (``cfg``) and every variant of
    ``variants`` (default :data:`ROBUST_VARIANTS`) on the batch q [B, Q]; robust = success
    under all of them. hand, obj as for :func:`evaluate` (names, Hand / ObjectMesh; a Scene as
    ``hand`` is the nominal scene; obj then None for a benchmark object, else its ObjectMesh). Every variant uses the nominal closing
    directions (no variant changes what they depend on: keypoints, object surface samples).
    prune=True runs the variants only on the nominal successes (the rest cannot be robust);
    prune="cascade" also drops a grasp once a variant fails it (same robust labels, fewer
    rollouts; per-variant counts then cover only the grasps each variant ran, ``evaluated``).
    On MJX the data variants reuse the nominal scene's compilation; shape variants compile
    their own (one per hand each). nominal_success [B] bool: the nominal labels of these q, already
    judged (a result file's ``success_<backend>``): the nominal rollouts are skipped (needs prune;
    the result's ``nominal`` is then None)."""
    variants = variants_lib.ROBUST_VARIANTS if variants is None else tuple(variants)
    if isinstance(hand, Scene):
        nominal_scene = hand
        hand, cfg = nominal_scene.hand, nominal_scene.cfg
        if obj is None:
            obj = objects_lib.load_object(nominal_scene.obj_name)
    else:
        hand = hands_lib.load_hand(hand) if isinstance(hand, str) else hand
        obj = obj if isinstance(obj, objects_lib.ObjectMesh) else objects_lib.load_object(obj)
        nominal_scene = make_scene(hand, obj, cfg)
    t0 = time.perf_counter()
    q = check_inputs(nominal_scene, q)
    B = len(q)
    if prune not in (False, True, "cascade"):
        raise ValueError(f"prune must be False, True or 'cascade', got {prune!r}")
    dirs = closing_directions_np(nominal_scene, q)
    if nominal_success is not None:
        nominal_success = np.asarray(nominal_success)
        if nominal_success.shape != (B,) or nominal_success.dtype != bool:
            raise ValueError(f"nominal_success: expected bool [{B}] (the labels of these q), got "
                             f"{nominal_success.dtype} {nominal_success.shape}")
        if not prune:
            raise ValueError("nominal_success needs prune=True or 'cascade' (without the nominal "
                             "rollouts there is no nominal SimResult to return)")
        nom, nom_success = None, nominal_success
    else:
        nom = evaluate(nominal_scene, None, q, backend=backend, nthread=nthread, directions=dirs)
        nom_success = nom.success
    seconds = [time.perf_counter() - t0]
    keep = nom_success.copy() if prune else np.ones(B, bool)
    results, evaluated = [], []
    for v in variants:
        t0 = time.perf_counter()
        if not keep.any():
            r = _pruned_result(empty_result(
                dirs.shape[1], cfg, nom.backend if nom is not None else resolve_backend(backend)), keep, B)
        else:
            sc = variant_scene(hand, obj, v, cfg)
            r = evaluate(sc, None, q[keep], backend=backend, nthread=nthread, directions=dirs[keep])
            if prune:
                r = _pruned_result(r, keep, B)
        results.append(r)
        evaluated.append(keep.copy())
        if prune == "cascade":
            keep = keep & r.success
        seconds.append(time.perf_counter() - t0)
    success = (np.stack([r.success for r in results]) if results else np.zeros((0, B), bool))
    robust = nom_success & np.all(success, 0)
    return RobustResult(nominal=nom, nominal_success=nom_success, variants=tuple(v.name for v in variants),
                        results=tuple(results),
                        success=success, robust=robust,
                        evaluated=np.stack(evaluated) if evaluated else np.zeros((0, B), bool),
                        seconds=tuple(seconds))
