"""Pretraining of the morpho-kinematic robot encoder (paper Sec. III-D): data, step, loop, metrics.

Data (:mod:`mango_jax.dataset.pairs`): each step takes one seen hand (round robin; the list is
the ``hands.<split>`` entry of ``mango_jax/data/splits/benchmark.json``) and ``batch_size`` pairs
``(q1, q2)`` of random configurations, as keypoints computed on the device.

Step: ``train_step(state, batch) -> (state, metrics)``, pure and jitted. ``L_pre = L_morph +
kin_weight * L_kin`` (paper: kin_weight = 1). With ``no_kin`` (the paper's "w/o kinematic
awareness" ablation) the encoder gets gradients from L_morph only; the decoder is still fitted,
on ``stop_gradient(Phi)``, as a probe, so both encoders get the same reconstruction metric.

Loop: tqdm progress, orbax checkpoints in ``<workdir>/checkpoints`` (resumed automatically),
resolved config in ``<workdir>/config.json``, log lines in ``<workdir>/metrics.jsonl``.

CLI (:mod:`mango_jax.train.cli`)::

    python -m mango_jax pretrain [train] --workdir runs/pretrain --config.steps=20000
    python -m mango_jax pretrain train --workdir runs/pretrain_nokin --config.no_kin=true
    python -m mango_jax pretrain evaluate --workdir runs/pretrain --workdir runs/pretrain_nokin
    python -m mango_jax pretrain export --workdir runs/pretrain --out robot_encoder.msgpack
"""
from __future__ import annotations

import dataclasses
import functools
import json
import os
import time
from pathlib import Path
from typing import Any, Callable

import flax.serialization
import flax.struct
import jax
import jax.numpy as jnp
import numpy as np
import optax

from mango_jax import config as _config
from mango_jax import hands
from mango_jax.assets import split_hands
from mango_jax.assets.fileio import atomic_write
from mango_jax.config import apply_overrides, config_to_dict
from mango_jax.dataset.pairs import HandArrays, HandSampler, PairBatch, make_sampler
from mango_jax.nets.robot_encoder import (DecoderConfig, EncoderConfig, FkDecoder, PalmFrame,
                                          RobotEncoder, kin_loss, match_ranks, morph_loss,
                                          param_count)
from mango_jax.train.runs import (Interrupt, MetricsWindow, check_resumable, checkpoint_manager,
                                 restore_latest, save_or_stop, truncate_metrics)

__all__ = [
    "PretrainConfig", "PairBatch", "TrainState", "HandSampler", "apply_overrides", "config_to_dict",
    "config_from_dict", "make_sampler", "init_state", "make_train_step", "loss_fn", "train",
    "evaluate", "load_checkpoint", "export_release", "load_release", "make_encode_fn",
    "split_hands", "training_hands", "HandArrays",
]


@dataclasses.dataclass(frozen=True)
class PretrainConfig:
    """Pretraining hyperparameters. The paper gives tau, alpha, D and the loss; the optimiser
    settings follow DRO's pretraining (Adam, lr 1e-4, batch 32), which the paper builds on."""
    encoder: EncoderConfig = EncoderConfig()
    decoder: DecoderConfig = DecoderConfig()
    tau: float = 0.1                 # contrastive temperature (paper)
    alpha: float = 0.1               # contact-weight floor (paper)
    # L_pre = L_morph + kin_weight * L_kin. The paper's sum (1) leaves L_kin's encoder gradient
    # 100-800x below L_morph's at a trained state (L_kin is in m^2). At 10 L_kin carries 1/11 to
    # 1/48 of it and matching stays within 0.01 top-1 of no L_kin at equal steps; 100 and 1e3
    # cost matching and recon alike (RESULTS.md, "the weight of L_kin"; pretrain evaluate
    # reports the ratio).
    kin_weight: float = 10.0
    no_kin: bool = False             # ablation: encoder trained without L_kin
    batch_size: int = 32             # pairs per step (all of one hand)
    pair_max_angle: float = 0.0      # 0: q1, q2 independent (paper). > 0 (radians): q2's wrist
                                     # orientation is q1's turned by <= this angle (DRO: pi/6)
    lr: float = 1e-4
    grad_clip: float = 0.0           # global-norm clip; 0 = off
    steps: int = 30000
    seed: int = 0
    split: str = "seen"              # benchmark.json hands entry used for training
    train_hands: tuple[str, ...] = ()  # subset of that split (tests); empty = the whole split
    log_every: int = 100
    ckpt_every: int = 2000
    keep_checkpoints: int = 2
    time_limit_s: float = 0.0        # stop (with a checkpoint) after this much wall time; 0 = off
    eval_pairs: int = 64             # configuration pairs per hand in evaluate()
    eval_seed: int = 12345


# Fields that may change between a run and its resumption (they do not change the model).
_RESUMABLE = {"steps", "log_every", "ckpt_every", "keep_checkpoints", "eval_pairs", "eval_seed",
              "time_limit_s"}


# ------------------------------------------------------------------------------------ config

def config_from_dict(d: dict, cls=PretrainConfig):
    """Inverse of :func:`config_to_dict` for pretraining configs."""
    return _config.config_from_dict(d, cls)


def validate(cfg: PretrainConfig) -> PretrainConfig:
    """Raise ValueError on a config that cannot train, before anything is written (a batch of 0
    fails deep in JAX; 0 or negative steps would exit 0 having done nothing)."""
    _config.validate_positive(cfg, ("batch_size", "steps", "lr", "log_every", "ckpt_every",
                                    "keep_checkpoints", "tau", "encoder.k"))
    if cfg.eval_pairs < 1:
        raise ValueError(f"config eval_pairs must be > 0, got {cfg.eval_pairs}")
    return cfg


def training_hands(cfg: PretrainConfig) -> list[str]:
    """The hands this config trains on; refuses any hand outside the split (e.g. unseen ones)."""
    from mango_jax.assets.resolve import check_split_hands
    return check_split_hands(list(cfg.train_hands) or split_hands(cfg.split), cfg.split,
                             "unseen hands must never be used for pretraining")


# ------------------------------------------------------------------------------------ model

@flax.struct.dataclass
class TrainState:
    """step: [] int32 (steps done); params: {'encoder', 'decoder'}; opt_state: optax state."""
    step: jax.Array
    params: Any
    opt_state: Any


def networks(cfg: PretrainConfig) -> tuple[RobotEncoder, FkDecoder]:
    return (RobotEncoder(cfg.encoder),
            FkDecoder(cfg.decoder, length_scale=cfg.encoder.length_scale))


def make_optimizer(cfg: PretrainConfig) -> optax.GradientTransformation:
    chain = [optax.clip_by_global_norm(cfg.grad_clip)] if cfg.grad_clip > 0 else []
    return optax.chain(*chain, optax.adam(cfg.lr))


def init_params(key: jax.Array, cfg: PretrainConfig, n_keypoints: int) -> dict:
    enc, dec = networks(cfg)
    k_enc, k_dec = jax.random.split(key)
    pts = jnp.zeros((1, n_keypoints, 3), jnp.float32) + jnp.linspace(0, 0.1, n_keypoints)[:, None]
    p_enc = jax.jit(enc.init)(k_enc, pts)     # jitted: one program, not one per op (train.field.init_params)
    phi = jnp.zeros((1, n_keypoints, cfg.encoder.dim), jnp.float32)
    code = jnp.zeros((1, n_keypoints, cfg.decoder.chain_depth, 4), jnp.float32)
    palm = PalmFrame(rot=jnp.eye(3)[None], pos=jnp.zeros((1, 3)))
    p_dec = jax.jit(dec.init)(k_dec, phi, code, palm)
    return {"encoder": p_enc, "decoder": p_dec}


def init_state(key: jax.Array, cfg: PretrainConfig, n_keypoints: int) -> TrainState:
    """Fresh TrainState, committed to the default device like the train step's outputs
    (uncommitted inputs would make the first and second train steps compile separately)."""
    def make(key):
        params = init_params(key, cfg, n_keypoints)
        return TrainState(step=jnp.zeros((), jnp.int32), params=params,
                          opt_state=make_optimizer(cfg).init(params))
    return jax.device_put(jax.jit(make)(key), jax.local_devices()[0])


def _terms(params: dict, batch: PairBatch, cfg: PretrainConfig, no_kin: bool):
    """(L_morph [], L_kin [], phi1, phi2, p1_hat, p2_hat), means over the batch's pairs."""
    enc, dec = networks(cfg)
    b = batch.p1.shape[0]
    phi = enc.apply(params["encoder"], jnp.concatenate([batch.p1, batch.p2], axis=0))
    phi1, phi2 = phi[:b], phi[b:]
    l_morph = morph_loss(phi1, phi2, batch.p1, cfg.tau).mean()
    phi_d1, phi_d2 = (jax.lax.stop_gradient(phi1), jax.lax.stop_gradient(phi2)) if no_kin \
        else (phi1, phi2)
    p2_hat = dec.apply(params["decoder"], phi_d1, batch.code2, batch.palm2)   # D_fk(Phi1, q2)
    p1_hat = dec.apply(params["decoder"], phi_d2, batch.code1, batch.palm1)   # D_fk(Phi2, q1)
    l_kin = kin_loss(p1_hat, batch.p1, p2_hat, batch.p2, batch.weights).mean()
    return l_morph, l_kin, phi1, phi2, p1_hat, p2_hat


def loss_fn(params: dict, batch: PairBatch, cfg: PretrainConfig) -> tuple[jax.Array, dict]:
    """L_pre on a batch (mean over pairs) and its metrics. Returns (loss [], metrics)."""
    l_morph, l_kin, phi1, phi2, p1_hat, p2_hat = _terms(params, batch, cfg, cfg.no_kin)
    loss = l_morph + cfg.kin_weight * l_kin
    err = 0.5 * (jnp.linalg.norm(p1_hat - batch.p1, axis=-1).mean()
                 + jnp.linalg.norm(p2_hat - batch.p2, axis=-1).mean())
    ranks = match_ranks(phi1, phi2)
    metrics = dict(loss=loss, l_morph=l_morph, l_kin=l_kin, recon_mm=1e3 * err,
                   top1=jnp.mean(ranks == 1), mean_rank=jnp.mean(ranks))
    return loss, metrics


def model_config(cfg: PretrainConfig) -> PretrainConfig:
    """``cfg`` with the run-length/logging fields reset: the static key of the compiled step, so
    that runs differing only in those fields (e.g. a resumed run with more steps) share it."""
    defaults = PretrainConfig()
    return dataclasses.replace(cfg, **{k: getattr(defaults, k) for k in _RESUMABLE})


@functools.partial(jax.jit, static_argnames=("cfg",), donate_argnums=0)
def _train_step(state: TrainState, batch: PairBatch, cfg: PretrainConfig):
    tx = make_optimizer(cfg)
    (_, metrics), grads = jax.value_and_grad(loss_fn, has_aux=True)(state.params, batch, cfg)
    updates, opt_state = tx.update(grads, state.opt_state, state.params)
    params = optax.apply_updates(state.params, updates)
    metrics["grad_norm"] = jnp.sqrt(sum(jnp.sum(jnp.square(g)) for g in jax.tree_util.tree_leaves(grads)))
    return TrainState(step=state.step + 1, params=params, opt_state=opt_state), metrics


def make_train_step(cfg: PretrainConfig) -> Callable[[TrainState, PairBatch], tuple[TrainState, dict]]:
    """Jitted pure step ``(state, batch) -> (state, metrics)``; ``state`` is donated."""
    return functools.partial(_train_step, cfg=model_config(cfg))


@functools.partial(jax.jit, static_argnames=("cfg",))
def term_grad_norms(params: dict, batch: PairBatch, cfg: PretrainConfig) -> dict:
    """Global norms of the encoder's gradient from each term of L_pre on one batch:
    ``{'morph': |d L_morph / d theta_E|, 'kin': |d (kin_weight L_kin) / d theta_E|}`` ([] each).
    Their ratio says whether both terms shape the encoder (the paper's unweighted sum: ~10^3)."""
    def norm(g):
        return jnp.sqrt(sum(jnp.sum(jnp.square(x)) for x in jax.tree_util.tree_leaves(g)))

    def term(i):
        def f(enc_params):
            out = _terms({**params, "encoder": enc_params}, batch, cfg, no_kin=False)
            return out[0] if i == 0 else cfg.kin_weight * out[1]
        return norm(jax.grad(f)(params["encoder"]))
    return {"morph": term(0), "kin": term(1)}


# ------------------------------------------------------------------------------------ loop

def train(cfg: PretrainConfig, workdir: str | os.PathLike, progress: bool = True) -> dict:
    """Train (or resume) until ``cfg.steps``. Returns a summary dict (last metrics, timing).

    A killed run restarts from its latest checkpoint in ``workdir`` with the same data stream:
    the data key of step s is ``fold_in(key(seed), s)`` and the hand is ``s % n_hands``.
    With ``time_limit_s`` the loop checkpoints and returns once that much time has passed since
    its first step (compilation included); rerunning the same command continues the run.
    """
    import orbax.checkpoint as ocp
    from tqdm import tqdm

    validate(cfg)
    workdir = Path(workdir)
    names = training_hands(cfg)
    check_resumable(workdir, cfg, _RESUMABLE)
    atomic_write(workdir / "config.json", json.dumps(config_to_dict(cfg), indent=1) + "\n")

    samplers = [make_sampler(hands.load_hand(n), cfg) for n in names]
    n_kp = {int(s.arrays.keypoints.body.shape[0]) for s in samplers}
    if len(n_kp) != 1:
        raise ValueError(f"training hands have different keypoint counts {n_kp}; reconvert them "
                         "with one n_keypoints (`make hands`)")
    key = jax.random.key(cfg.seed)
    k_init, k_data = jax.random.split(key)
    state = init_state(k_init, cfg, n_kp.pop())
    mngr = checkpoint_manager(workdir, cfg.keep_checkpoints)
    resumed = mngr.latest_step() is not None
    if resumed:
        state = restore_latest(mngr, state)
    start = int(state.step)
    step_fn = make_train_step(cfg)
    log_path = workdir / "metrics.jsonl"
    truncate_metrics(log_path, start)
    print(f"pretrain: workdir {workdir.resolve()} | hands {names} | devices {jax.devices()} | "
          f"params {param_count(state.params['encoder'])} encoder + "
          f"{param_count(state.params['decoder'])} decoder | "
          f"{'resumed at step ' + str(start) if resumed else 'from scratch'} -> {cfg.steps}",
          flush=True)

    window, last, t_mark, s_mark = MetricsWindow(workdir, start, cfg.log_every), {}, None, start
    t_start, stopped = time.perf_counter(), None
    t_first = None
    bar = tqdm(total=cfg.steps, initial=start, disable=not progress, dynamic_ncols=True,
               desc="pretrain" + (" (no_kin)" if cfg.no_kin else ""))
    with Interrupt() as intr:   # Ctrl-C saves a checkpoint at the current step, then returns
        for s in range(start, cfg.steps):
            batch = samplers[s % len(samplers)](jax.random.fold_in(k_data, s))
            state, m = step_fn(state, batch)
            window.add(m)
            done = s + 1
            if t_mark is None and done - start >= min(len(samplers), cfg.steps - start):
                # Every hand's sampler and the step have compiled: start the clock here.
                jax.block_until_ready(state.step)
                t_mark = t_first = time.perf_counter()
                s_mark = s_first = done
            if done % cfg.log_every == 0 or done == cfg.steps:
                row, now = window.mean(), time.perf_counter()
                if t_mark is not None and done > s_mark:
                    rate, t_mark, s_mark = (done - s_mark) / max(now - t_mark, 1e-9), now, done
                    row = row and dict(row, steps_per_s=rate)
                if row is not None:            # None: a partial window after a resume
                    last = dict(row, step=done)
                    with open(log_path, "a") as f:
                        f.write(json.dumps(last) + "\n")
                bar.set_postfix({k: f"{last[k]:.4g}" for k in
                                 ("loss", "l_morph", "l_kin", "top1", "recon_mm", "steps_per_s")
                                 if k in last})
            stop = save_or_stop(mngr, state, done, cfg.steps, cfg.ckpt_every, t_start,
                                cfg.time_limit_s, intr.hit, window=window)
            bar.update(1)
            if stop:
                stopped = stop
                break
    bar.close()
    mngr.wait_until_finished()
    summary = dict(last)
    if t_first is not None and int(state.step) > s_first:
        jax.block_until_ready(state.step)
        summary["train_steps_per_s"] = (int(state.step) - s_first) / (time.perf_counter() - t_first)
    summary["step"] = int(state.step)
    summary["resumed_from"] = start if resumed else None
    summary["stopped_by_time_limit"] = stopped == "time_limit"
    summary["stopped"] = stopped
    summary["wall_s"] = time.perf_counter() - t_start
    mngr.close()
    return summary


# ------------------------------------------------------------------------------------ loading

def load_checkpoint(workdir: str | os.PathLike, step: int | None = None) -> tuple[PretrainConfig, dict, int]:
    """(config, params {'encoder', 'decoder'}, step) of a run directory (latest step by default)."""
    import orbax.checkpoint as ocp
    workdir = Path(workdir)
    if not (workdir / "config.json").is_file():
        raise FileNotFoundError(f"{workdir / 'config.json'} not found; is {workdir} a pretrain "
                                "workdir (python -m mango_jax pretrain train --workdir ...)?")
    cfg = config_from_dict(json.loads((workdir / "config.json").read_text()))
    mngr = checkpoint_manager(workdir, cfg.keep_checkpoints)
    step = mngr.latest_step() if step is None else step
    if step is None:
        raise FileNotFoundError(f"no checkpoint under {workdir / 'checkpoints'}; train first")
    n_kp = hands.load_hand(training_hands(cfg)[0]).keypoints.body.shape[0]
    target = init_state(jax.random.key(0), cfg, int(n_kp))
    # the latest: fall back past a damaged step, as training does; a named step: exactly it
    state = (restore_latest(mngr, target) if step == mngr.latest_step() else
             mngr.restore(step, args=ocp.args.StandardRestore(target)))
    mngr.close()
    return cfg, state.params, int(state.step)


def export_release(workdir: str | os.PathLike, out: str | os.PathLike) -> Path:
    """Write params + resolved config of a run as one msgpack file (the release checkpoint)."""
    cfg, params, step = load_checkpoint(workdir)
    blob = {"config": json.dumps(config_to_dict(cfg)), "step": step,
            "params": jax.device_get(params)}
    out = Path(out)
    atomic_write(out, flax.serialization.msgpack_serialize(blob))
    return out


def load_release(path: str | os.PathLike) -> tuple[PretrainConfig, dict]:
    """(config, params {'encoder', 'decoder'}) from :func:`export_release`'s file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"release checkpoint {path} not found; run `make pretrain` or "
                                "python -m mango_jax pretrain export")
    blob = flax.serialization.msgpack_restore(path.read_bytes())
    cfg = config_from_dict(json.loads(blob["config"]))
    return cfg, jax.tree_util.tree_map(jnp.asarray, blob["params"])


def make_encode_fn(cfg: PretrainConfig) -> Callable[[dict, jax.Array], jax.Array]:
    """Pure ``encode(encoder_params, points [..., K, 3]) -> Phi [..., K, D]`` (jittable)."""
    enc = RobotEncoder(cfg.encoder)
    return lambda enc_params, points: enc.apply(enc_params, points)


# ------------------------------------------------------------------------------------ metrics

@functools.partial(jax.jit, static_argnames=("cfg",))
def _eval_pairs(params: dict, batch: PairBatch, cfg: PretrainConfig) -> dict:
    _, _, phi1, phi2, p1_hat, p2_hat = _terms(params, batch, cfg, no_kin=False)
    err = 0.5 * (jnp.linalg.norm(p1_hat - batch.p1, axis=-1)
                 + jnp.linalg.norm(p2_hat - batch.p2, axis=-1))
    return dict(ranks=match_ranks(phi1, phi2), err=err,
                l_kin=kin_loss(p1_hat, batch.p1, p2_hat, batch.p2, batch.weights),
                l_morph=morph_loss(phi1, phi2, batch.p1, cfg.tau))


def make_eval_fn(cfg: PretrainConfig) -> Callable[[dict, PairBatch], dict]:
    """Jitted ``(params, batch) -> per-pair arrays``: ranks [B, K], err [B, K] (m, mean of both
    directions), l_kin [B], l_morph [B]."""
    return functools.partial(_eval_pairs, cfg=model_config(cfg))


def evaluate(params: dict, cfg: PretrainConfig, hand_names: list[str] | None = None,
             n_pairs: int | None = None, seed: int | None = None,
             pair_max_angle: float = 0.0) -> dict[str, dict]:
    """Per-hand metrics on random configuration pairs (same pairs for every encoder).

    hand_names: default = the benchmark's seen + unseen hands (unseen = zero-shot).
    pair_max_angle: how pairs are drawn, independent of how the encoder was trained:
      0 = two independent random configurations (the protocol); > 0 = DRO-style pairs.
    Returns {hand: {top1, mean_rank, recon_mm, l_kin, l_morph, K, pairs}}:
      top1: fraction of configuration-1 keypoints whose nearest configuration-2 descriptor
        (cosine) is their true partner; mean_rank: mean rank of the partner (1 = best, K worst);
      recon_mm: mean |D_fk(Phi, q') - P(q')| over keypoints and both directions, millimetres.
    """
    hand_names = hand_names or (split_hands("seen") + split_hands("unseen"))
    n_pairs = n_pairs or cfg.eval_pairs
    seed = cfg.eval_seed if seed is None else seed
    f = make_eval_fn(cfg)
    data_cfg = dataclasses.replace(cfg, pair_max_angle=pair_max_angle)
    out = {}
    for i, name in enumerate(hand_names):
        sampler = make_sampler(hands.load_hand(name), data_cfg, batch_size=n_pairs)
        batch = sampler(jax.random.fold_in(jax.random.key(seed), i))
        r = jax.device_get(f(params, batch))
        gn = jax.device_get(term_grad_norms(params, batch, model_config(cfg)))
        out[name] = dict(top1=float(np.mean(r["ranks"] == 1)), mean_rank=float(np.mean(r["ranks"])),
                         recon_mm=1e3 * float(np.mean(r["err"])), l_kin=float(np.mean(r["l_kin"])),
                         l_morph=float(np.mean(r["l_morph"])), K=int(r["ranks"].shape[-1]),
                         pairs=n_pairs, pair_max_angle=pair_max_angle,
                         grad_morph=float(gn["morph"]), grad_kin=float(gn["kin"]),
                         grad_ratio=float(gn["morph"] / max(float(gn["kin"]), 1e-30)))
    return out


def format_table(results: dict[str, dict[str, dict]]) -> str:
    """Markdown table of {run: {hand: metrics}}."""
    lines = ["| run | hand | top-1 match | mean rank (of K) | recon error (mm) "
             "| grad-norm ratio morph/kin |", "| --- | --- | --- | --- | --- | --- |"]
    for run, per_hand in results.items():
        for hand, m in per_hand.items():
            lines.append(f"| {run} | {hand} | {m['top1']:.3f} | {m['mean_rank']:.2f} (of {m['K']}) "
                         f"| {m['recon_mm']:.2f} | {m.get('grad_ratio', float('nan')):.3g} |")
    return "\n".join(lines)


def write_eval_record(results: dict[str, dict[str, dict]], path, command: str, device: str,
                      note: str = "") -> Path:
    """The evaluate() table of several runs as a results record (see mango_jax.eval.records)."""
    from mango_jax.eval import records
    rows = [[run, hand, round(m["top1"], 3), round(m["mean_rank"], 2), round(m["recon_mm"], 2),
             f"{m.get('grad_ratio', float('nan')):.3g}"]
            for run, per_hand in results.items() for hand, m in per_hand.items()]
    return records.write_record(path, command=command, device=device, note=note,
                                columns=["encoder run", "hand", "top-1 match", "mean rank (of K)",
                                         "recon error (mm)", "grad-norm ratio L_morph / L_kin"],
                                rows=rows, numbers=results)
