"""Realisation oracle (issue 19, item 3): realise grasps from the ground-truth field M*.

For each seen hand, validation grasps (HandGrasps.val rows; cmap.train objects only, the loader
refuses any other), spread over the objects round-robin: M* = fields.field(P_e(q*), prims),
q0 = handmodel.initial_q (one key per grasp row), q = realise(M*, q0). Reported per hand:
keypoint error mean_i |P_i(q) - P_i(q*)| (mm; also at q0), the final loss terms, the primitive
depth max_i(-s_i), and (unless --no-sim) the simulation test on MuJoCo C: success rate and
MuJoCo's max hand-object penetration at q; the same test on q* itself as the reference.
``--restarts K`` realises each grasp from K initial_q draws and keeps the lowest final energy
(``optim.realise.best_of``; the reported q0 error is that of the kept run's start).
``--q0 near`` starts from ``initial_q(near=q*)``: the primitive facing the grasp's palm and the
roll closest to its orientation, the start the field model's training samples pair with their
grasp (field data ``q0=nearest``), so the ceiling of a network trained that way.
``--init-pick K`` (a diagnostic that uses the answer) starts instead from the one of K initial_q
draws whose keypoints are nearest P(q*): it separates "the optimiser cannot travel around the
object from a far start" from "it cannot realise the field from a near one".
This is the ceiling of the method with a perfect field model.
``--variant NAME`` (Table II, :mod:`mango_jax.eval.ablations`): that variant's primitive set (kind,
G) and field kind (M* and the guidance), so each ablation's ceiling sits beside its success
(``--out runs/ablations/NAME/oracle.json`` is read by ``python -m mango_jax ablations table``).

    python experiments/realise_oracle.py [--hands shadowhand,allegro,barrett] [--n 48]
        [--set steps=200 lr=0.1 ...] [--no-sim] [--out experiments/results/realise_oracle.json]
        [--speed 64] [--restarts 4] [--init-pick 32] [--variant euclidean]
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import os
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from mango_jax import assets, config as config_lib, fields, sim
from mango_jax.assets import fileio
from mango_jax.hands import handmodel
from mango_jax.dataset import field_data as fd
from mango_jax.optim.realise import RealiseConfig, best_of, realise_batch

SEEN = ("shadowhand", "allegro", "barrett")


def pick_rows(hg: fd.HandGrasps, n: int) -> np.ndarray:
    """n validation rows, round-robin over the objects (object order, then row order)."""
    by_obj = [list(hg.val[hg.obj[hg.val] == o]) for o in np.unique(hg.obj[hg.val])]
    out = []
    while len(out) < n and any(by_obj):
        for rows in by_obj:
            if rows and len(out) < n:
                out.append(rows.pop(0))
    return np.asarray(out, np.int64)


def git_commit() -> str:
    try:
        c = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True).stdout.strip()
        return c + ("+dirty" if dirty else "")
    except OSError:
        return "unknown"


def run_hand(name: str, objects: list[str], prims_all, n: int, cfg: RealiseConfig, batch: int,
             seed: int, do_sim: bool, init_pick: int = 1, restarts: int = 1,
             q0_mode: str = "uniform", select_at: tuple[int, ...] = ()) -> dict:
    hm = handmodel.hand_model(name)
    hg = fd.load_hand_grasps(hm, objects, fd.FieldDataConfig())
    rows = pick_rows(hg, n)
    kp = jax.jit(jax.vmap(lambda q: handmodel.keypoints(hm, q)))
    mfield = jax.jit(jax.vmap(lambda p, pr: fields.field(p, pr, cfg.field)))
    init = jax.jit(jax.vmap(lambda k, pr: handmodel.initial_q(k, hm, pr)))
    init_near = jax.jit(jax.vmap(lambda k, pr, qs: handmodel.initial_q(k, hm, pr, near=qs)))
    base = jax.random.key(seed)
    q_out, q0_out, infos = [], [], []
    all_q, all_trace = [], []      # --select-at: every restart's q [K, B, Q] and loss_trace [K, B, T]
    t_compile, t_run = 0.0, 0.0
    for c0 in range(0, len(rows), batch):
        r = rows[c0:c0 + batch]
        pad = np.concatenate([r, np.repeat(r[-1:], batch - len(r))])   # one shape, one compile
        ps = jax.tree_util.tree_map(lambda a: a[jnp.asarray(hg.obj[pad])], prims_all)
        m_star = mfield(jnp.asarray(hg.p_star[pad]), ps)
        keys = jax.vmap(lambda i: jax.random.fold_in(base, i))(jnp.asarray(pad))
        q0 = init(keys, ps) if q0_mode == "uniform" else init_near(keys, ps, jnp.asarray(hg.q[pad]))
        if init_pick > 1:   # diagnostic: of init_pick draws, the q0 nearest the true grasp
            cand = jnp.stack([init(jax.vmap(jax.random.fold_in, (0, None))(keys, k), ps)
                              for k in range(init_pick)])                       # [K, B, Q]
            d = jnp.stack([jnp.linalg.norm(kp(c) - jnp.asarray(hg.p_star[pad]), axis=-1).mean(-1)
                           for c in cand])                                       # [K, B]
            q0 = cand[jnp.argmin(d, 0), jnp.arange(batch)]
        t = time.perf_counter()
        q, info = jax.block_until_ready(realise_batch(hm, ps, m_star, q0, cfg))
        dt = time.perf_counter() - t
        if c0 == 0:
            t_compile = dt
            t = time.perf_counter()
            q, info = jax.block_until_ready(realise_batch(hm, ps, m_star, q0, cfg))
            dt = time.perf_counter() - t
            t_compile -= dt
        t_run += dt
        if restarts > 1:    # K starts per grasp (the first is the plain run), lowest energy kept
            qs, infos_k, q0s = [q], [info], [q0]
            for k in range(1, restarts):
                q0k = init(jax.vmap(jax.random.fold_in, (0, None))(keys, k), ps)
                qk, ik = jax.block_until_ready(realise_batch(hm, ps, m_star, q0k, cfg))
                qs.append(qk); infos_k.append(ik); q0s.append(q0k)
            stack = lambda xs: jax.tree_util.tree_map(lambda *a: jnp.stack(a), *xs)
            pick = jnp.argmin(stack(infos_k)["loss"], axis=0)
            q, info = best_of(stack(qs), stack(infos_k))
            q0 = stack(q0s)[pick, jnp.arange(batch)]
            if select_at:
                all_q.append(np.asarray(stack(qs))[:, :len(r)])
                all_trace.append(np.asarray(stack(infos_k)["loss_trace"])[:, :len(r)])
        k = len(r)
        q_out.append(np.asarray(q)[:k])
        q0_out.append(np.asarray(q0)[:k])
        infos.append({key: np.asarray(v)[:k] for key, v in info.items()})
    q, q0 = np.concatenate(q_out), np.concatenate(q0_out)
    info = {key: np.concatenate([i[key] for i in infos]) for key in infos[0]}
    p_star = hg.p_star[rows]
    err = 1e3 * np.linalg.norm(np.asarray(kp(jnp.asarray(q))) - p_star, axis=-1).mean(-1)
    err0 = 1e3 * np.linalg.norm(np.asarray(kp(jnp.asarray(q0))) - p_star, axis=-1).mean(-1)
    n_chunks = -(-len(rows) // batch)
    out = dict(hand=name, n=int(len(rows)), n_objects=int(len(np.unique(hg.obj[rows]))),
               kp_err_mm=dict(mean=float(err.mean()), median=float(np.median(err)),
                              p90=float(np.percentile(err, 90)),
                              frac_below_10mm=float(np.mean(err < 10)),
                              frac_below_20mm=float(np.mean(err < 20))),
               kp_err0_mm=float(err0.mean()),
               loss=dict(loss0=float(info["loss0"].mean()), final=float(info["loss"].mean()),
                         guide=float(info["guide"].mean()), pen=float(info["pen"].mean()),
                         self=float(info["self"].mean()),
                         frac_loss_fell=float(np.mean(info["loss"] < info["loss0"]))),
               prim_depth_mm=dict(mean=float(1e3 * info["depth"].mean()),
                                  max=float(1e3 * info["depth"].max())),
               compile_s=round(t_compile, 1),
               realise_grasps_per_s=round(n_chunks * batch / t_run, 2), batch=batch)
    per = dict(rows=rows.tolist(), kp_err_mm=err.round(2).tolist(), kp_err0_mm=err0.round(2).tolist(),
               loss=info["loss"].round(4).tolist())
    if do_sim:
        succ, pen, succ_star, pen_star = [], [], [], []
        t = time.perf_counter()
        for o in np.unique(hg.obj[rows]):
            sel = hg.obj[rows] == o
            scene = sim.make_scene(name, objects[o])
            res = sim.evaluate(scene, None, q[sel], backend="c")
            ref = sim.evaluate(scene, None, hg.q[rows][sel], backend="c")
            succ.append((np.flatnonzero(sel), res.success, res.penetration))
            succ_star.append((np.flatnonzero(sel), ref.success, ref.penetration))
        t_sim = time.perf_counter() - t
        s = np.zeros(len(rows), bool); pe = np.zeros(len(rows)); s_star = np.zeros(len(rows), bool)
        pe_star = np.zeros(len(rows))
        for (i, a, b), (_, c, d) in zip(succ, succ_star):
            s[i], pe[i], s_star[i], pe_star[i] = a, b, c, d
        out["sim"] = dict(success_rate=float(s.mean()), n_success=int(s.sum()),
                          success_rate_q_star=float(s_star.mean()),
                          penetration_mm=dict(mean=float(1e3 * pe.mean()), p95=float(1e3 * np.percentile(pe, 95)),
                                              max=float(1e3 * pe.max())),
                          penetration_q_star_mm=dict(mean=float(1e3 * pe_star.mean()),
                                                     max=float(1e3 * pe_star.max())),
                          success_rate_err_below_20mm=(float(s[err < 20].mean()) if np.any(err < 20) else None),
                          seconds=round(t_sim, 1), backend="c")
        per["success"] = s.astype(int).tolist()
        if select_at and restarts > 1:
            out["select_at"] = select_by_early_energy(name, objects, hg.obj[rows], np.concatenate(all_q, 1),
                                                      np.concatenate(all_trace, 1), select_at)
    out["per_grasp"] = per
    return out


def speed(name: str, objects: list[str], prims_all, cfg: RealiseConfig, batch: int) -> dict:
    """Grasps/s of realise_batch on one object (shared primitives), after compilation."""
    hm = handmodel.hand_model(name)
    ps = jax.tree_util.tree_map(lambda a: a[0], prims_all)
    keys = jax.random.split(jax.random.key(1), batch)
    q0 = jax.vmap(lambda k: handmodel.initial_q(k, hm, ps))(keys)
    m_hat = jax.vmap(lambda q: fields.field(handmodel.keypoints(hm, q), ps))(q0) * 0.5
    jax.block_until_ready(realise_batch(hm, ps, m_hat, q0, cfg))
    t = time.perf_counter()
    jax.block_until_ready(realise_batch(hm, ps, m_hat, q0, cfg))
    dt = time.perf_counter() - t
    return dict(hand=name, object=objects[0], batch=batch, steps=cfg.steps, seconds=round(dt, 2),
                grasps_per_s=round(batch / dt, 2), ms_per_grasp_step=round(1e3 * dt / batch / max(cfg.steps, 1), 3))


def ablations_eval_base():
    """The Table II evaluation config (its realisation settings are the oracle's base)."""
    from mango_jax.eval.table2 import AblationConfig
    return AblationConfig().eval


def select_by_early_energy(name: str, objects: list[str], obj: np.ndarray, qs: np.ndarray,
                           traces: np.ndarray, steps: tuple[int, ...]) -> dict:
    """Which restart the energy picks if it is read before step s instead of at the end: every
    restart's final q [K, n, Q] judged (C), then, per s, the success of the restart of lowest
    energy before step s (traces [K, n, T]; s >= T reads the last one, before the final step;
    ``best_of`` reads the energy after it), and
    the share where any restart succeeds (the ceiling of any pick)."""
    k, n = qs.shape[:2]
    succ = np.zeros((k, n), bool)
    for o in np.unique(obj):
        sel = obj == o
        scene = sim.make_scene(name, objects[o])
        res = sim.evaluate(scene, None, qs[:, sel].reshape(-1, qs.shape[-1]), backend="c")
        succ[:, sel] = res.success.reshape(k, -1)
    t_last = traces.shape[-1]
    out = {"restarts": int(k), "any_restart": float(succ.any(0).mean()),
           "each_restart": succ.mean(1).round(4).tolist()}
    for s in steps:
        e = traces[..., min(s, t_last - 1)]
        out[f"pick_before_step_{s}"] = float(succ[np.argmin(e, 0), np.arange(n)].mean())
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--hands", default=",".join(SEEN))
    p.add_argument("--n", type=int, default=48, help="validation grasps per hand")
    p.add_argument("--batch", type=int, default=16, help="grasps per compiled call")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", nargs="*", default=[], help="RealiseConfig overrides key=value")
    p.add_argument("--no-sim", action="store_true")
    p.add_argument("--q0", choices=("uniform", "near"), default="uniform",
                   help="uniform: initial_q as at inference; near: initial_q(near=q*), the start the "
                        "field model's training samples pair with their grasp (data.q0=nearest)")
    p.add_argument("--restarts", type=int, default=1,
                   help="realise each grasp from this many initial_q draws and keep the lowest "
                        "final energy (optim.realise.best_of; no simulation, no answer used)")
    p.add_argument("--select-at", default="",
                   help="with --restarts: also judge every restart and report the success of the pick "
                        "by the energy before these steps (comma-separated), e.g. 25,50,100")
    p.add_argument("--init-pick", type=int, default=1,
                   help="diagnostic: q0 = the nearest to the true grasp of this many initial_q draws "
                        "(uses the answer; 1 = plain initial_q)")
    p.add_argument("--speed", type=int, default=0, help="also time a batch of this many grasps")
    p.add_argument("--variant", default=None,
                   help="an ablation variant (python -m mango_jax ablations list): its primitives and field")
    p.add_argument("--primitives-root", default=None, help="root of the primitive sets (default: the package's)")
    p.add_argument("--out", default=None, help="JSON record (appended to a list with --append)")
    p.add_argument("--append", action="store_true")
    args = p.parse_args(argv)
    objects = list(assets.split_objects(fd.TRAIN_SPLIT))
    if args.variant:
        from mango_jax.eval import ablations
        v = ablations.get(args.variant)
        cfg = ablations.eval_config(v, ablations_eval_base(), "").realise
        cfg = config_lib.apply_overrides(cfg, args.set)
        prims_all = fields.with_sigma_floor(fd.load_primitives(objects, v.objects, args.primitives_root, v.g),
                                            dict(v.train).get("data.sigma_floor", 0.0))
    else:
        cfg = config_lib.apply_overrides(RealiseConfig(), args.set)
        prims_all = fd.load_primitives(objects, root=args.primitives_root)
    cfg.validate()
    hands_out = []
    for name in args.hands.split(","):
        r = run_hand(name, objects, prims_all, args.n, cfg, args.batch, args.seed, not args.no_sim,
                     args.init_pick, args.restarts, args.q0,
                     tuple(int(x) for x in args.select_at.split(",") if x))
        short = {k: v for k, v in r.items() if k != "per_grasp"}
        print(json.dumps(short), flush=True)
        hands_out.append(r)
    rec = dict(date=datetime.datetime.now().isoformat(timespec="seconds"), git_commit=git_commit(),
               machine="2-core CPU", cpu_count=os.cpu_count(), jax=jax.__version__,
               device=str(jax.devices()[0].platform),
               command="python " + " ".join([os.path.relpath(__file__)] + (sys.argv[1:] if argv is None else argv)),
               config=dataclasses.asdict(cfg), split=fd.TRAIN_SPLIT, grasps="HandGrasps.val rows",
               q0=(f"handmodel.initial_q ({args.q0}), key fold_in(seed, row)" if args.init_pick <= 1 else
                   f"diagnostic: of {args.init_pick} initial_q draws the one nearest P(q*)"),
               init_pick=args.init_pick, restarts=args.restarts, seed=args.seed, variant=args.variant,
               hands=hands_out)
    if args.speed:
        rec["speed"] = [speed(n, objects, prims_all, cfg, args.speed) for n in args.hands.split(",")]
        print(json.dumps(rec["speed"]), flush=True)
    if args.out:
        data = rec
        if args.append and os.path.exists(args.out):
            with open(args.out) as f:
                old = json.load(f)
            data = (old if isinstance(old, list) else [old]) + [rec]
        elif args.append:
            data = [rec]
        fileio.atomic_write(args.out, json.dumps(data, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
