"""Training of the interaction-field model (paper Sec. III-E): loss, jitted step, loop, release.

``L = lambda_reg * L_reg + lambda_kl * KL`` with L_reg = (1/NG) sum_ij w_i |log1p M^_ij - log1p M*_ij|
(M* by :func:`mango_jax.fields.field` at the grasp-state keypoints) and the CVAE's KL to N(0, I).
Paper defaults: lambda_reg 10, lambda_kl 0.01, Adam 1e-5 with a schedule (here linear warm-up and
cosine decay), batch 24, 150 epochs.

Each step takes one seen hand (round robin) and ``batch_size`` of its training grasps drawn with
replacement by a key that depends only on (seed, step), so a resumed run sees the same stream. The
step is data-parallel over every local device (``jax.sharding``: the batch is split over a 1-D mesh,
parameters replicated). Checkpoints (orbax) in ``<workdir>/checkpoints``, the resolved config in
``<workdir>/config.json``, metrics in ``<workdir>/metrics.jsonl``; SIGINT and the time limit save
a checkpoint before returning.

CLI (:mod:`mango_jax.train.cli`)::

    python -m mango_jax train --workdir runs/field [--config.epochs=150 --config.time_limit_s=540]
    python -m mango_jax train export --workdir runs/field --out mango_jax/data/field_model.msgpack
"""
from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import flax.serialization
import flax.struct
import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P

from mango_jax import assets, config as config_lib, fields
from mango_jax.assets.fileio import atomic_write
from mango_jax.dataset import field_data as fd
from mango_jax.hands import handmodel
from mango_jax.nets.field_net import FieldNet, FieldNetConfig
from mango_jax.nets.robot_encoder import RobotEncoder
from mango_jax.train import pretrain
from mango_jax.train.runs import (Interrupt, MetricsWindow, check_resumable, checkpoint_manager,
                                 restore_latest, save_or_stop, truncate_metrics)

RELEASE = assets.package_data("field_model.msgpack")   # read only
ENCODERS = {"full": "robot_encoder.msgpack", "nokin": "robot_encoder_nokin.msgpack"}
FORMAT = "mango-field-model-v1"


@dataclasses.dataclass(frozen=True)
class FieldTrainConfig:
    net: FieldNetConfig = FieldNetConfig()
    data: fd.FieldDataConfig = fd.FieldDataConfig()
    fields: str = "mahalanobis"         # mahalanobis | euclidean (ablation Q4)
    encoder: str = "full"               # full | nokin (ablation Q3), or a release path
    lambda_reg: float = 10.0            # paper
    lambda_kl: float = 0.01             # paper
    lr: float = 1e-5                    # paper (Adam)
    warmup_steps: int = 500
    final_lr_fraction: float = 0.1      # cosine decay to lr * this at the last step
    batch_size: int = 24                # paper
    epochs: float = 150.0               # paper
    seed: int = 0
    hands_split: str = "seen"
    train_hands: tuple[str, ...] = ()   # subset of the split (tests); empty = whole split
    train_objects: tuple[str, ...] = ()  # subset of cmap.train (tests); empty = whole split
    log_every: int = 100
    eval_every: int = 2000               # steps between validation passes
    val_max: int = 0                     # cap on validation grasps per hand (0 = all)
    ckpt_every: int = 2000
    keep_checkpoints: int = 2
    time_limit_s: float = 0.0            # checkpoint and return after this long; 0 = off
    stop_at_step: int = 0                # checkpoint and return at this step (benchmarks); 0 = off


# Fields that may change when a run is resumed (they do not change the model or its data stream).
_RESUMABLE = {"log_every", "eval_every", "ckpt_every", "keep_checkpoints", "time_limit_s", "epochs",
              "val_max", "stop_at_step"}


def validate(cfg: FieldTrainConfig) -> FieldTrainConfig:
    """Raise ValueError on a config that cannot train (before anything is written)."""
    config_lib.validate_positive(cfg, ("batch_size", "epochs", "lr", "log_every", "eval_every",
                                       "ckpt_every", "keep_checkpoints", "net.d", "net.dz", "net.knn"))
    if cfg.stop_at_step < 0:
        raise ValueError(f"config stop_at_step={cfg.stop_at_step} must be >= 0 (0 = off)")
    if cfg.fields not in fields.KINDS:
        raise ValueError(f"config fields={cfg.fields!r}; valid: {fields.KINDS}")
    if cfg.data.q0 not in fd.Q0_PAIRINGS:
        raise ValueError(f"config data.q0={cfg.data.q0!r}; valid: {fd.Q0_PAIRINGS}")
    if cfg.data.objects not in fd.OBJECT_KINDS:
        raise ValueError(f"config data.objects={cfg.data.objects!r}; valid: {sorted(fd.OBJECT_KINDS)}")
    if cfg.data.primitives_g < 0:
        raise ValueError(f"config data.primitives_g={cfg.data.primitives_g} must be >= 0 (0 = committed G)")
    if not (math.isfinite(cfg.data.sigma_floor) and cfg.data.sigma_floor >= 0):
        raise ValueError(f"config data.sigma_floor={cfg.data.sigma_floor} must be >= 0 (metres; 0 = off)")
    if cfg.encoder not in ENCODERS and not Path(cfg.encoder).is_file():
        raise ValueError(f"config encoder={cfg.encoder!r}: neither {sorted(ENCODERS)} nor a release file")
    if cfg.net.d % cfg.net.heads:
        raise ValueError(f"config net.d={cfg.net.d} must be divisible by net.heads={cfg.net.heads}")
    n_dev = jax.device_count()
    if cfg.batch_size % n_dev:
        raise ValueError(f"batch_size {cfg.batch_size} must be divisible by the {n_dev} devices "
                         f"({jax.process_count()} process(es))")
    return cfg


def encoder_path(cfg: FieldTrainConfig) -> Path:
    return assets.PACKAGE_DATA / ENCODERS[cfg.encoder] if cfg.encoder in ENCODERS else Path(cfg.encoder)


# ------------------------------------------------------------------------------------ data

@dataclasses.dataclass(frozen=True, eq=False)
class FieldData:
    """Everything a run reads: objects, per-hand models and grasps (device copies), the encoder."""
    objects: list[str]
    prims: fields.PrimitiveSet            # [O, G, ...]
    hands: list[handmodel.HandModel]
    grasps: list[fd.HandGrasps]
    dev: list[tuple[jax.Array, jax.Array, jax.Array]]  # per hand (q [n, Q], p_star [n, N, 3], obj [n])
    enc_cfg: Any
    enc_params: Any
    data_hash: str

    @property
    def n_train(self) -> int:
        return sum(len(g.train) for g in self.grasps)


def load_data(cfg: FieldTrainConfig) -> FieldData:
    from mango_jax.assets.resolve import check_object_names, check_split_hands
    names = check_split_hands(list(cfg.train_hands) or assets.split_hands(cfg.hands_split),
                              cfg.hands_split, "unseen hands are never trained on")
    objects = check_object_names(list(cfg.train_objects) or assets.split_objects(fd.TRAIN_SPLIT))
    prims = fields.with_sigma_floor(fd.load_primitives(objects, cfg.data.objects, cfg.data.primitives_root or None,
                                                       cfg.data.primitives_g), cfg.data.sigma_floor)
    hms = [handmodel.hand_model(n) for n in names]
    grasps = [fd.load_hand_grasps(hm, objects, cfg.data) for hm in hms]
    enc_cfg, enc_params = pretrain.load_release(encoder_path(cfg))
    dev = [(jnp.asarray(g.q), jnp.asarray(g.p_star), jnp.asarray(g.obj)) for g in grasps]
    return FieldData(objects=objects, prims=prims, hands=hms, grasps=grasps, dev=dev,
                     enc_cfg=enc_cfg.encoder, enc_params=enc_params["encoder"],
                     data_hash=fd.data_hash(grasps, objects, cfg.data.objects, prims))


def batch_for(data: FieldData, h: int, rows: jax.Array, key: jax.Array, cfg: FieldTrainConfig):
    q, p_star, obj = data.dev[h]
    return fd.make_batch(key, rows, data.hands[h], q, p_star, obj, data.prims, data.enc_params,
                         enc_cfg=data.enc_cfg, init_cfg=cfg.data.init, q0=cfg.data.q0)


def train_rows(data: FieldData, h: int, key: jax.Array, b: int) -> jax.Array:
    tr = data.grasps[h].train
    return jnp.asarray(tr)[jax.random.randint(key, (b,), 0, len(tr))]


# ------------------------------------------------------------------------------------ model

@flax.struct.dataclass
class TrainState:
    step: jax.Array
    params: Any
    opt_state: Any


def total_steps(cfg: FieldTrainConfig, n_train: int) -> int:
    return max(1, math.ceil(cfg.epochs * n_train / cfg.batch_size))


def schedule(cfg: FieldTrainConfig, steps: int) -> optax.Schedule:
    return optax.warmup_cosine_decay_schedule(
        init_value=0.0, peak_value=cfg.lr, warmup_steps=min(cfg.warmup_steps, steps // 2),
        decay_steps=steps, end_value=cfg.lr * cfg.final_lr_fraction)


def make_optimizer(cfg: FieldTrainConfig, steps: int) -> optax.GradientTransformation:
    return optax.adam(schedule(cfg, steps))


def init_params(key: jax.Array, cfg: FieldTrainConfig, n: int, g: int, d_r: int) -> Any:
    net = FieldNet(cfg.net)
    z = jnp.zeros
    prims = fields.PrimitiveSet(mu=jax.random.normal(key, (g, 3)) * 0.05,
                                rot=jnp.tile(jnp.eye(3), (g, 1, 1)), sigma=jnp.full((g, 3), 0.01),
                                normal=jnp.tile(jnp.array([1.0, 0, 0]), (g, 1)))
    # jitted: run eagerly, init compiles every op of the network on its own (about 280 programs,
    # 11 s of a tiny run's start on a CPU), and none of them is big enough for the persistent cache
    return jax.jit(net.init)(key, z((n, d_r)), z((n, 3)), prims, z((n, d_r)), z((n, 3)), z((cfg.net.dz,)))


def loss_fn(params, batch: fd.FieldBatch, key: jax.Array, cfg: FieldTrainConfig):
    """(loss [], metrics) of a batch: L_reg, KL, and the field error on contact pairs."""
    net = FieldNet(cfg.net)
    b = batch.p0.shape[0]
    eps = jax.random.normal(key, (b, cfg.net.dz))
    y, mu, logvar = jax.vmap(net.apply, in_axes=(None, 0, 0, 0, 0, 0, 0))(
        params, batch.fr0, batch.p0, batch.prims, batch.fr_star, batch.p_star, eps)
    m_star = jax.vmap(lambda p, pr: fields.field(p, pr, cfg.fields))(batch.p_star, batch.prims)
    l_reg = fields.log_l1(jnp.expm1(y), m_star, batch.weights).mean()
    kl = (0.5 * jnp.sum(jnp.exp(logvar) + mu ** 2 - 1.0 - logvar, axis=-1)).mean()
    loss = cfg.lambda_reg * l_reg + cfg.lambda_kl * kl
    return loss, dict(loss=loss, l_reg=l_reg, kl=kl, **field_errors(jnp.expm1(y), m_star))


def field_errors(m_hat: jax.Array, m_star: jax.Array) -> dict:
    """Mean |M^ - M*| over contact pairs (M* < 1) and near pairs (M* < 3), in the field's units."""
    out = {}
    for name, thr in (("contact_err", 1.0), ("near_err", 3.0)):
        mask = m_star < thr
        out[name] = jnp.sum(jnp.abs(m_hat - m_star) * mask) / jnp.maximum(jnp.sum(mask), 1)
        out[name.replace("err", "pairs")] = jnp.sum(mask).astype(jnp.float32)
    return out


@functools.partial(jax.jit, static_argnames=("cfg", "steps"), donate_argnums=0)
def train_step(state: TrainState, batch: fd.FieldBatch, key: jax.Array, *, cfg: FieldTrainConfig,
               steps: int):
    """One optimiser step ``(state, batch, key) -> (state, metrics)``; pure, state donated."""
    (_, m), grads = jax.value_and_grad(loss_fn, has_aux=True)(state.params, batch, key, cfg)
    updates, opt_state = make_optimizer(cfg, steps).update(grads, state.opt_state, state.params)
    m["grad_norm"] = jnp.sqrt(sum(jnp.sum(jnp.square(g)) for g in jax.tree_util.tree_leaves(grads)))
    return TrainState(step=state.step + 1, params=optax.apply_updates(state.params, updates),
                      opt_state=opt_state), m


@functools.partial(jax.jit, static_argnames=("cfg",))
def eval_step(params, batch: fd.FieldBatch, key: jax.Array, mask: jax.Array, *, cfg: FieldTrainConfig):
    """Validation sums over valid rows (mask [B]): posterior L_reg / KL and prior-z L_reg."""
    net = FieldNet(cfg.net)
    b = batch.p0.shape[0]
    eps = jax.random.normal(key, (b, cfg.net.dz))
    y, mu, logvar = jax.vmap(net.apply, in_axes=(None, 0, 0, 0, 0, 0, 0))(
        params, batch.fr0, batch.p0, batch.prims, batch.fr_star, batch.p_star, eps)
    y_prior = jax.vmap(lambda a, p, pr, z: net.apply(params, a, p, pr, z, method=FieldNet.sample))(
        batch.fr0, batch.p0, batch.prims, eps)
    m_star = jax.vmap(lambda p, pr: fields.field(p, pr, cfg.fields))(batch.p_star, batch.prims)
    reg = jax.vmap(fields.log_l1)(jnp.expm1(y), m_star, batch.weights)
    reg_prior = jax.vmap(fields.log_l1)(jnp.expm1(y_prior), m_star, batch.weights)
    kl = 0.5 * jnp.sum(jnp.exp(logvar) + mu ** 2 - 1.0 - logvar, axis=-1)
    mask_f = mask.astype(jnp.float32)
    err_mask = (m_star < 1.0) & mask[:, None, None]
    return dict(l_reg=jnp.sum(reg * mask_f), l_reg_prior=jnp.sum(reg_prior * mask_f),
                kl=jnp.sum(kl * mask_f), n=jnp.sum(mask_f),
                contact_abs=jnp.sum(jnp.abs(jnp.expm1(y) - m_star) * err_mask),
                contact_n=jnp.sum(err_mask).astype(jnp.float32))


def _one_device(tree):
    """Replicated arrays as their copy on this process's first device (the validation batches are
    built there; a jit mixing them with arrays over several devices is refused)."""
    return jax.tree_util.tree_map(
        lambda x: x.addressable_data(0) if isinstance(x, jax.Array) and len(x.sharding.device_set) > 1
        else x, tree)


def val_batches(data: FieldData, cfg: FieldTrainConfig):
    """Yield (hand index, batch, key, mask [B]) over every hand's validation rows in batches of
    cfg.batch_size (the last padded with its first row, mask False there), each with its fixed
    q0 key: the same draws every call, so anything judged on them (the run's validation, a
    baseline) sees the same pre-grasps."""
    b = cfg.batch_size
    for h, g in enumerate(data.grasps):
        rows = g.val if not cfg.val_max else g.val[:cfg.val_max]
        for i in range(0, len(rows), b):
            chunk = rows[i:i + b]
            mask = np.arange(b) < len(chunk)
            padded = np.concatenate([chunk, np.full(b - len(chunk), chunk[0], np.int32)])
            key = jax.random.fold_in(jax.random.key(cfg.seed + 7919), h * 100003 + i)
            yield h, batch_for(data, h, jnp.asarray(padded), key, cfg), key, mask


def evaluate(params, data: FieldData, cfg: FieldTrainConfig) -> dict:
    """Validation metrics per hand and overall, on fixed q0 and z draws (the same every call)."""
    params = _one_device(params)
    accs = [{} for _ in data.grasps]
    for h, batch, key, mask in val_batches(data, cfg):
        r = jax.device_get(eval_step(params, batch, jax.random.fold_in(key, 1), jnp.asarray(mask),
                                     cfg=model_config(cfg)))
        accs[h] = {k: accs[h].get(k, 0.0) + float(v) for k, v in r.items()}
    out = {g.hand: _finish(a) for g, a in zip(data.grasps, accs)}
    out["all"] = _finish({k: sum(a.get(k, 0.0) for a in accs) for k in set().union(*accs)})
    return out


def _finish(acc: dict) -> dict:
    n = max(acc.get("n", 0.0), 1.0)
    return dict(l_reg=acc.get("l_reg", 0.0) / n, l_reg_prior=acc.get("l_reg_prior", 0.0) / n,
                kl=acc.get("kl", 0.0) / n,
                contact_err=acc.get("contact_abs", 0.0) / max(acc.get("contact_n", 0.0), 1.0),
                contact_pairs=acc.get("contact_n", 0.0), grasps=int(acc.get("n", 0)))


# Fields no jitted function reads (data and encoder enter as arrays; data.init is read by
# synthesis, so it stays): with the resumable ones they are at their defaults in the static key.
_NOT_TRACED = {"encoder", "seed", "hands_split", "train_hands", "train_objects"}


def model_config(cfg: FieldTrainConfig) -> FieldTrainConfig:
    """cfg with the fields the compiled steps never read at their defaults: their static key, so
    runs that differ only there (a resumed run's time limit, another encoder release or primitive
    set of the same G: ablation variants) share one compilation."""
    d = FieldTrainConfig()
    data = dataclasses.replace(d.data, init=cfg.data.init)
    return dataclasses.replace(cfg, data=data, **{k: getattr(d, k) for k in _RESUMABLE | _NOT_TRACED})


def for_jit(fm: "FieldModel") -> "FieldModel":
    """``fm`` with its static parts reduced to what compiled code reads (model_config, no
    metadata) and the primitives' sigma floor (``synthesize`` applies it): releases of one
    architecture and floor then share a compilation of ``api.synthesize``."""
    cfg = model_config(fm.cfg)
    cfg = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, sigma_floor=fm.cfg.data.sigma_floor))
    return fm.replace(cfg=cfg, meta_json="{}")


# ------------------------------------------------------------------------------------ loop

def _mesh() -> Mesh:
    """Every device of every process (one process, or several with ``jax.distributed``)."""
    return Mesh(np.asarray(jax.devices()), ("data",))


def _shard_batch(batch, mesh: Mesh):
    """Split every array's leading (batch) axis over the mesh's devices. With several processes
    each builds the same global batch (same keys) and puts the rows of its own devices."""
    return _put(batch, NamedSharding(mesh, P("data")))


def _replicate(tree, mesh: Mesh):
    return _put(tree, NamedSharding(mesh, P()))


def _put(tree, sharding: NamedSharding):
    """device_put onto ``sharding``; with several processes (where device_put only reaches this
    process's devices) from the host value, which every process holds the same."""
    if jax.process_count() == 1:
        return jax.device_put(tree, sharding)

    def one(x):
        x = np.asarray(x)
        return jax.make_array_from_callback(x.shape, sharding, lambda idx: x[idx])
    return jax.tree_util.tree_map(one, tree)


def init_state(key: jax.Array, cfg: FieldTrainConfig, data: FieldData, steps: int) -> TrainState:
    n = data.hands[0].n_keypoints
    g = data.prims.mu.shape[1]
    d_r = data.enc_cfg.dim
    params = init_params(key, cfg, n, g, d_r)
    return TrainState(step=jnp.zeros((), jnp.int32), params=params,
                      opt_state=make_optimizer(cfg, steps).init(params))


def train(cfg: FieldTrainConfig, workdir: str | os.PathLike, progress: bool = True) -> dict:
    """Train (or resume) the field model until ``cfg.epochs``; returns a summary dict."""
    import orbax.checkpoint as ocp
    from tqdm import tqdm

    validate(cfg)
    workdir = Path(workdir)
    check_resumable(workdir, cfg, _RESUMABLE, legacy=_legacy)
    data = load_data(cfg)
    steps = total_steps(cfg, data.n_train)
    # Several processes (jax.distributed) share the workdir: process 0 writes the files, all of
    # them take part in the (orbax, multi-process) checkpoints.
    main = jax.process_index() == 0
    workdir.mkdir(parents=True, exist_ok=True)
    if main:
        atomic_write(workdir / "config.json", json.dumps(config_lib.config_to_dict(cfg), indent=1) + "\n")
    mesh = _mesh()
    key = jax.random.key(cfg.seed)
    k_init, k_data, k_loss = jax.random.split(key, 3)
    state = init_state(k_init, cfg, data, steps)
    mngr = checkpoint_manager(workdir, cfg.keep_checkpoints)
    resumed = mngr.latest_step() is not None
    if resumed:
        state = restore_latest(mngr, state)
    state = _replicate(state, mesh)
    start = int(state.step)
    if main:
        truncate_metrics(workdir / "metrics.jsonl", start)
    mcfg = model_config(cfg)
    n_par = sum(x.size for x in jax.tree_util.tree_leaves(state.params))
    print(f"train{'' if jax.process_count() == 1 else f' (process {jax.process_index()} of {jax.process_count()})'}: "
          f"workdir {workdir.resolve()} | hands {[h.name for h in data.hands]} | "
          f"{data.n_train} train grasps, {sum(len(g.val) for g in data.grasps)} val | objects "
          f"{len(data.objects)} ({cfg.data.objects}) | fields {cfg.fields} | encoder {cfg.encoder} | "
          f"params {n_par} | devices {jax.device_count()} | data {data.data_hash} | "
          f"{'resumed at step ' + str(start) if resumed else 'from scratch'} -> {steps} steps "
          f"({cfg.epochs:g} epochs)", flush=True)
    log_path = workdir / "metrics.jsonl"
    n_h = len(data.hands)
    window, t_start = MetricsWindow(workdir, start, cfg.log_every, write=main), time.perf_counter()
    t_clock = s_clock = None
    stopped = None
    bar = tqdm(total=steps, initial=start, disable=not (progress and main), dynamic_ncols=True, desc="train")
    with Interrupt() as intr:
        for s in range(start, steps):
            h = s % n_h
            ks = jax.random.fold_in(k_data, s)
            rows = train_rows(data, h, jax.random.fold_in(ks, 0), cfg.batch_size)
            batch = _shard_batch(batch_for(data, h, rows, jax.random.fold_in(ks, 1), cfg), mesh)
            state, m = train_step(state, batch, jax.random.fold_in(k_loss, s), cfg=mcfg, steps=steps)
            window.add(m)
            done = s + 1
            if t_clock is None and done - start >= min(n_h, steps - start):
                jax.block_until_ready(state.step)   # every hand's batch and the step compiled
                t_clock, s_clock = time.perf_counter(), done
            record = None
            if (done % cfg.log_every == 0 or done == steps) and (record := window.mean()):
                record.update(step=done, epoch=done * cfg.batch_size / data.n_train,
                              lr=float(schedule(cfg, steps)(done)))
                if t_clock is not None and done > s_clock:
                    record["steps_per_s"] = (done - s_clock) / (time.perf_counter() - t_clock)
                bar.set_postfix({k: f"{record[k]:.4g}" for k in ("loss", "l_reg", "kl", "steps_per_s")
                                 if k in record})
            if done % cfg.eval_every == 0 or done == steps:
                val = evaluate(state.params, data, cfg)
                record = dict(record or {"step": done}, val=val)
                bar.write(f"step {done}: val l_reg {val['all']['l_reg']:.4f} "
                          f"(prior z {val['all']['l_reg_prior']:.4f}), kl {val['all']['kl']:.2f}")
            if record is not None and main:
                with open(log_path, "a") as f:
                    f.write(json.dumps(record) + "\n")
            stop = save_or_stop(mngr, state, done, steps, cfg.ckpt_every, t_start,
                                cfg.time_limit_s, intr.hit, to_host=jax.process_count() == 1,
                                window=window, stop_at_step=cfg.stop_at_step)
            bar.update(1)
            if stop:
                stopped = stop
                break
    bar.close()
    mngr.wait_until_finished()
    mngr.close()
    end = int(state.step)
    summary = dict(step=end, total_steps=steps, epochs_done=end * cfg.batch_size / data.n_train,
                   resumed_from=start if resumed else None, stopped=stopped,
                   wall_s=time.perf_counter() - t_start, data_hash=data.data_hash, params=int(n_par))
    if t_clock is not None and end > s_clock:
        summary["steps_per_s"] = (end - s_clock) / (time.perf_counter() - t_clock)
    stats = getattr(jax.local_devices()[0], "memory_stats", lambda: None)() or {}
    if "peak_bytes_in_use" in stats:
        summary["peak_memory_gib"] = stats["peak_bytes_in_use"] / 2**30
    return summary


# ------------------------------------------------------------------------------------ release

# Keys added (or whose default changed) after releases were saved, with the value those older
# configs were trained under: a saved dict without the key meant this, not today's default.
_OLD_DEFAULTS: dict[tuple[str, ...], Any] = {
    ("data", "grasps"): "nominal",     # before training set v2: every stored grasp
}


def _legacy(d: dict) -> dict:
    """A saved config dict with each key of :data:`_OLD_DEFAULTS` it lacks filled as it was then."""
    d = dict(d)
    for path, value in _OLD_DEFAULTS.items():
        node = d
        for k in path[:-1]:
            node[k] = dict(node.get(k, {}))
            node = node[k]
        node.setdefault(path[-1], value)
    return d


def saved_config(d: dict) -> FieldTrainConfig:
    """A FieldTrainConfig from a saved dict (workdir config.json, release); a key it lacks takes
    its default (or its old value, :func:`_legacy`)."""
    return config_lib.config_from_dict(_legacy(d), FieldTrainConfig)


def load_checkpoint(workdir: str | os.PathLike) -> tuple[FieldTrainConfig, Any, int, FieldData]:
    workdir = Path(workdir)
    if not (workdir / "config.json").is_file():
        raise FileNotFoundError(f"{workdir / 'config.json'} not found; is {workdir} a field-model "
                                "workdir (python -m mango_jax train --workdir ...)?")
    cfg = saved_config(json.loads((workdir / "config.json").read_text()))
    data = load_data(cfg)
    steps = total_steps(cfg, data.n_train)
    mngr = checkpoint_manager(workdir, cfg.keep_checkpoints)
    if mngr.latest_step() is None:
        raise FileNotFoundError(f"no checkpoint under {workdir / 'checkpoints'}; train first")
    state = restore_latest(mngr, init_state(jax.random.key(0), cfg, data, steps))
    mngr.close()
    return cfg, state.params, int(state.step), data


def export_release(workdir: str | os.PathLike, out: str | os.PathLike) -> Path:
    """One msgpack file: params, config, data hash, steps and epochs seen, encoder used."""
    cfg, params, step, data = load_checkpoint(workdir)
    enc = encoder_path(cfg)
    blob = {"format": FORMAT, "config": json.dumps(config_lib.config_to_dict(cfg)), "step": step,
            "epochs": step * cfg.batch_size / data.n_train, "data_hash": data.data_hash,
            "objects": json.dumps(data.objects), "hands": json.dumps([h.name for h in data.hands]),
            "encoder_file": enc.name, "encoder_sha256": assets.file_sha256(enc),
            "params": jax.device_get(params)}
    out = Path(out)
    atomic_write(out, flax.serialization.msgpack_serialize(blob))
    return out


@flax.struct.dataclass
class FieldModel:
    """A loaded release, a pytree (pass it into jitted code): network params and the robot
    encoder's params it was trained with; static: both configs and the release's metadata."""
    params: Any
    enc_params: Any
    cfg: FieldTrainConfig = flax.struct.field(pytree_node=False, default=None)
    enc_cfg: Any = flax.struct.field(pytree_node=False, default=None)
    meta_json: str = flax.struct.field(pytree_node=False, default="{}")

    @property
    def meta(self) -> dict:
        return json.loads(self.meta_json)


def load_release(path: str | os.PathLike = RELEASE, encoder: str | os.PathLike | None = None) -> FieldModel:
    """Load a field-model release (on any backend). ``encoder`` overrides the encoder file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"field-model release {path} not found; train one with `make train`")
    try:
        blob = flax.serialization.msgpack_restore(path.read_bytes())
    except Exception as e:  # noqa: BLE001
        raise ValueError(f"{path} is not a field-model release ({type(e).__name__}); re-export it "
                         "with python -m mango_jax train export") from None
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise ValueError(f"{path} is not a {FORMAT} release (format {blob.get('format') if isinstance(blob, dict) else None!r})")
    cfg = saved_config(json.loads(blob["config"]))
    enc = Path(encoder) if encoder else encoder_path(cfg)
    if not enc.is_file():
        enc = assets.PACKAGE_DATA / blob["encoder_file"]
    enc_cfg, enc_params = pretrain.load_release(enc)
    if assets.file_sha256(enc) != blob["encoder_sha256"]:
        print(f"warning: {enc} differs from the encoder {path.name} was trained with", file=sys.stderr)
    meta = {k: blob[k] for k in ("step", "epochs", "data_hash", "encoder_file", "encoder_sha256")}
    meta.update(objects=json.loads(blob["objects"]), hands=json.loads(blob["hands"]))
    params = jax.tree_util.tree_map(jnp.asarray, blob["params"])
    return FieldModel(params=params, enc_params=enc_params["encoder"], cfg=cfg,
                      enc_cfg=enc_cfg.encoder, meta_json=json.dumps(meta, sort_keys=True))


def predict_field(fm: FieldModel, hm: handmodel.HandModel, prims: fields.PrimitiveSet, q0: jax.Array,
                  z: jax.Array, p_star: jax.Array | None = None) -> jax.Array:
    """M^ [N, G] for one pre-grasp q0 [Q] and latent z [dz] (jittable; vmap for a batch).

    With ``p_star`` [N, 3] (grasp-state keypoints) z is read as posterior noise, i.e. the field is
    the model's reconstruction of that grasp; without it z is a prior sample N(0, I).
    """
    prims = fields.with_sigma_floor(prims, fm.cfg.data.sigma_floor)   # as trained (idempotent)
    enc = RobotEncoder(fm.enc_cfg)
    net = FieldNet(fm.cfg.net)
    p0 = handmodel.keypoints(hm, q0)
    fr0 = enc.apply(fm.enc_params, p0[None])[0]
    if p_star is None:
        y = net.apply(fm.params, fr0, p0, prims, z, method=FieldNet.sample)
    else:
        fr_star = enc.apply(fm.enc_params, p_star[None])[0]
        y = net.apply(fm.params, fr0, p0, prims, fr_star, p_star, z)[0]
    return jnp.expm1(y)
