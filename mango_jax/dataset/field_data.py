"""Training samples of the interaction-field model: (hand, object, q*) from the committed grasp set.

Host side (once): every seen hand's grasps on ``cmap.train`` objects
(:func:`mango_jax.dataset.grasps.load_grasps`), their grasp-state keypoints P_e(q*) by MJX forward
kinematics, a 5% validation hold-out per (hand, object) pair, and the objects' primitives stacked
[O, G]. Only ``cmap.train`` objects are ever read: a grasp on any other object is refused.

Device side (per step, jitted once per hand): B grasps of one hand, a fresh pre-grasp q0 per
sample (:func:`mango_jax.hands.handmodel.initial_q`, the realisation's own initialisation), and the
frozen robot encoder's descriptors at P_e(q0) and at P_e(q*).
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from mango_jax import assets, gaussians
from mango_jax.dataset.candidates import stable_seed
from mango_jax.dataset.grasps import load_grasps
from mango_jax.fields import PrimitiveSet, primitive_set
from mango_jax.hands import handmodel
from mango_jax.hands.handmodel import HandModel, InitConfig
from mango_jax.nets.robot_encoder import EncoderConfig, RobotEncoder

TRAIN_SPLIT = "cmap.train"
# Primitive sets by the ``objects`` switch: the splatting-fitted Gaussians and the two ablations.
OBJECT_KINDS = {"gaussians": "", "meshfit": "mesh_fitted", "pointcloud": "point_cloud"}
DEFAULT_G = 256   # G of the committed sets (paper); other budgets live in a "g<G>" subfolder


@dataclasses.dataclass(frozen=True)
class FieldDataConfig:
    objects: str = "gaussians"        # gaussians | meshfit | pointcloud (ablations Q5, Q6)
    # Pairing of a sample's q0 with its grasp: "nearest" draws q0 facing the grasp's palm (the
    # network learns the grasp to realise from a given start), "uniform" independently of it.
    q0: str = "nearest"
    # Which stored grasps: "robust" (training set v2, the default: nominal success and every
    # variant of sim.ROBUST_VARIANTS, labels merged by `make robust`) or "nominal" (every stored
    # grasp: the set the v1 release was trained on).
    grasps: str = "robust"
    # With grasps="robust" (training set v2), kept grasps also start at most this deep in the
    # object (m; the simulation test's penetration at q; 0 = no bound). Deeper grasps hold by the
    # solver pushing bodies apart more than by friction: their robust rate falls with depth
    # (experiments/results/robust.md, "Penetration"). "nominal" (the set v1 was trained on) keeps all.
    max_penetration: float = 0.01
    val_fraction: float = 0.05        # held out per (hand, object) pair
    split_seed: int = 0
    init: InitConfig = InitConfig()
    # Primitive budget G (ablation: accuracy against cost). 0 or DEFAULT_G = the committed sets;
    # another G reads ``<primitives_root>/g<G>/`` (python -m mango_jax gaussians budgets).
    primitives_g: int = 0
    primitives_root: str = ""         # folder of the primitive sets ("" = the package's)
    # Every primitive's sigma raised to at least this (m) before targets, network inputs and the
    # realisation see it (fields.with_sigma_floor); 0 = the primitives as fitted (the paper).
    sigma_floor: float = 0.0


def primitives_dir(kind: str = "gaussians", root: Path | str | None = None, g: int = 0) -> Path:
    """The folder of one primitive set: ``root[/g<G>][/<kind subfolder>]``."""
    if kind not in OBJECT_KINDS:
        raise ValueError(f"unknown objects kind {kind!r}; valid: {sorted(OBJECT_KINDS)}")
    d = Path(root) if root else gaussians.COMMITTED
    if g and g != DEFAULT_G:
        d = d / f"g{g}"
    sub = OBJECT_KINDS[kind]
    return d / sub if sub else d


def primitives_path(name: str, kind: str = "gaussians", root: Path | str | None = None,
                    g: int = 0) -> Path:
    return primitives_dir(kind, root, g) / f"{name}.npz"


def config_primitives_path(name: str, cfg: FieldDataConfig) -> Path:
    """Where ``cfg`` (kind, G, root) reads object ``name``'s primitives."""
    return primitives_path(name, cfg.objects, cfg.primitives_root, cfg.primitives_g)


def load_primitives(names: list[str], kind: str = "gaussians", root: Path | str | None = None,
                    g: int = 0) -> PrimitiveSet:
    """Stacked primitives of ``names`` -> PrimitiveSet [O, G, ...] (one G for all; ``g`` > 0
    picks the set of that budget and checks it)."""
    sets = []
    for n in names:
        path = primitives_path(n, kind, root, g)
        if not path.is_file():
            raise FileNotFoundError(f"no primitives at {path}; fit them (python -m mango_jax gaussians "
                                    f"{'budgets --budgets ' + str(g) if g and g != DEFAULT_G else 'fit'} {n})")
        p, _ = gaussians.load_npz(path)
        sets.append(primitive_set(p, label=str(path), expect_g=sets[0].n if sets else (g or None)))
    return jax.tree_util.tree_map(lambda *a: jnp.stack(a), *sets)


@dataclasses.dataclass(frozen=True, eq=False)
class HandGrasps:
    """One hand's grasps (host arrays): q [n, Q], obj [n] int32 index into the object list,
    p_star [n, N, 3] keypoints at q (m), train [n_train] / val [n_val] int32 row indices."""
    hand: str
    q: np.ndarray
    obj: np.ndarray
    p_star: np.ndarray
    train: np.ndarray
    val: np.ndarray


def split_rows(obj: np.ndarray, fraction: float, seed: int, hand: str) -> tuple[np.ndarray, np.ndarray]:
    """(train rows, val rows): ``fraction`` of each object's rows (at least one) held out,
    chosen by a seed that depends only on (seed, hand, object index)."""
    train, val = [], []
    for o in np.unique(obj):
        rows = np.flatnonzero(obj == o)
        rng = np.random.default_rng(stable_seed("field-val", seed, hand, int(o)))
        rows = rng.permutation(rows)
        k = max(1, int(round(fraction * len(rows)))) if fraction > 0 else 0
        val.append(rows[:k])
        train.append(rows[k:])
    return np.sort(np.concatenate(train)).astype(np.int32), np.sort(np.concatenate(val)).astype(np.int32)


@jax.jit
def _fk_batch(hm: HandModel, q: jax.Array) -> jax.Array:
    return jax.vmap(lambda qi: handmodel.keypoints(hm, qi))(q)


def grasp_keypoints(hm: HandModel, q: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """P_e(q) for q [n, Q] -> [n, N, 3] float32 (chunked MJX FK)."""
    out = [np.asarray(_fk_batch(hm, jnp.asarray(q[i:i + chunk], jnp.float32)))
           for i in range(0, len(q), chunk)]
    return np.concatenate(out) if out else np.zeros((0, hm.n_keypoints, 3), np.float32)


def load_hand_grasps(hm: HandModel, objects: list[str], cfg: FieldDataConfig,
                     grasps_dir: Path | None = None) -> HandGrasps:
    """The committed grasps of ``hm``'s hand on ``objects`` (all in cmap.train)."""
    train_objects = set(assets.split_objects(TRAIN_SPLIT))
    bad = sorted(set(objects) - train_objects)
    if bad:
        raise ValueError(f"objects {bad} are not in {TRAIN_SPLIT}; the field model never reads "
                         "test objects")
    z = load_grasps(hm.name, **({} if grasps_dir is None else {"out": grasps_dir}))
    names = np.asarray(z["object"])
    outside = sorted(set(names.tolist()) - train_objects)
    if outside:
        raise ValueError(f"grasp set of {hm.name!r} holds objects outside {TRAIN_SPLIT}: {outside[:5]}")
    index = {n: i for i, n in enumerate(objects)}
    keep = np.array([n in index for n in names])
    if cfg.grasps == "robust":
        if z.get("robust") is None:
            raise ValueError(f"the grasp set of {hm.name!r} has no robust labels; merge them with "
                             "`python -m mango_jax data robust --judged DIR` or train on "
                             "--config.data.grasps=nominal")
        keep &= z["robust"]
        if cfg.max_penetration < 0:
            raise ValueError(f"data.max_penetration must be >= 0 (m; 0: no bound), got "
                             f"{cfg.max_penetration}")
        if cfg.max_penetration > 0:
            keep &= np.asarray(z["penetration"]) <= cfg.max_penetration
    elif cfg.grasps != "nominal":
        raise ValueError(f"unknown data.grasps {cfg.grasps!r}; valid: robust, nominal")
    q = np.asarray(z["q"], np.float32)[keep]
    if q.shape[-1] != hm.nq:
        raise ValueError(f"grasps of {hm.name!r} have {q.shape[-1]} joints, the hand model {hm.nq}; "
                         "regenerate them (python -m mango_jax data data) or reconvert the hand")
    obj = np.array([index[n] for n in names[keep]], np.int32)
    if len(q) == 0:
        raise ValueError(f"no grasps of {hm.name!r} on the requested objects")
    train, val = split_rows(obj, cfg.val_fraction, cfg.split_seed, hm.name)
    return HandGrasps(hand=hm.name, q=q, obj=obj, p_star=grasp_keypoints(hm, q), train=train, val=val)


def data_hash(grasps: list[HandGrasps], objects: list[str], kind: str, prims: PrimitiveSet) -> str:
    """sha256 (first 16 hex) of the training data: every hand's q and objects, and the primitives."""
    h = hashlib.sha256()
    for g in sorted(grasps, key=lambda g: g.hand):
        h.update(g.hand.encode())
        h.update(np.ascontiguousarray(g.q).tobytes())
        h.update(np.ascontiguousarray(g.obj).tobytes())
    h.update("|".join(objects).encode() + kind.encode())
    for leaf in jax.tree_util.tree_leaves(prims):
        h.update(np.asarray(leaf).tobytes())
    return h.hexdigest()[:16]


@struct.dataclass
class FieldBatch:
    """B samples: fr0 [B,N,D] descriptors at P0; p0 [B,N,3]; fr_star [B,N,D] and p_star [B,N,3] at
    the grasp; prims PrimitiveSet [B,G,...]; weights [B,N] contact weights."""
    fr0: jax.Array
    p0: jax.Array
    fr_star: jax.Array
    p_star: jax.Array
    prims: PrimitiveSet
    weights: jax.Array


Q0_PAIRINGS = ("nearest", "uniform")


@functools.partial(jax.jit, static_argnames=("enc_cfg", "init_cfg", "q0"))
def make_batch(key: jax.Array, rows: jax.Array, hm: HandModel, q_all: jax.Array, p_star_all: jax.Array,
               obj_all: jax.Array, objects: PrimitiveSet, enc_params, *,
               enc_cfg: EncoderConfig, init_cfg: InitConfig, q0: str = "nearest") -> FieldBatch:
    """Samples for grasp rows [B] of one hand: fresh q0 per sample (key), frozen descriptors.

    q_all [n, Q], p_star_all [n, N, 3], obj_all [n] int32 (device copies of HandGrasps); objects
    [O, G, ...]; q0: pairing of q0 with the grasp (FieldDataConfig.q0);
    enc_params / enc_cfg: the frozen robot encoder (a pretrain release).
    """
    p_star = p_star_all[rows]
    prims = jax.tree_util.tree_map(lambda a: a[obj_all[rows]], objects)
    keys = jax.random.split(key, rows.shape[0])
    if q0 == "nearest":
        q_init = jax.vmap(lambda k, pr, qs: handmodel.initial_q(k, hm, pr, init_cfg, near=qs))(
            keys, prims, q_all[rows])
    else:
        q_init = jax.vmap(lambda k, pr: handmodel.initial_q(k, hm, pr, init_cfg))(keys, prims)
    p0 = jax.vmap(lambda q: handmodel.keypoints(hm, q))(q_init)
    phi = jax.lax.stop_gradient(RobotEncoder(enc_cfg).apply(enc_params, jnp.concatenate([p0, p_star])))
    b = rows.shape[0]
    return FieldBatch(fr0=phi[:b], p0=p0, fr_star=phi[b:], p_star=p_star, prims=prims,
                      weights=jnp.broadcast_to(hm.weights, (b, hm.weights.shape[0])))
