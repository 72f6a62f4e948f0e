"""The graspdata stage: training grasp set, contact priors, optimisation baseline.

Commands (``python -m mango_jax.graspdata CMD``):

* ``data``: for every seen hand and ``cmap.train`` object, synthesise candidates
  (:mod:`mango_jax.synth`), judge them with :func:`mango_jax.sim.evaluate`, drop near-duplicates
  and keep the successes in ``mango_jax/data/grasps/<hand>/<object>.npz`` (written atomically;
  finished pairs are skipped, so an interrupted run resumes).
* ``priors``: contact prior per seen hand from its training grasps (paper Sec. III-D), saved as
  ``hands_mjcf/<hand>/contact_prior.npy`` with a picture in ``experiments/results/``.
* ``baseline``: the synthesiser as a method on the test splits (100 grasps per object, 3 seeds),
  cached per (hand, split, object) for resume.
* ``report``: writes ``experiments/results/graspdata.md`` from the grasp files and the cache.

Test objects and unseen hands are never touched by ``data`` and ``priors`` (checked).
"""
from __future__ import annotations

import argparse
import dataclasses
import io
import json
import sys
import time
import zlib
from pathlib import Path

import numpy as np

from . import assets
from .fileio import atomic_write
from . import synth as synth_lib

REPO_ROOT = Path(__file__).resolve().parent.parent
GRASPS_DIR = assets.PACKAGE_DATA / "grasps"
RESULTS_DIR = REPO_ROOT / "experiments" / "results"
BASELINE_CACHE = RESULTS_DIR / "graspdata_baseline"
REPORT = RESULTS_DIR / "graspdata.md"
TRAIN_SPLIT = "cmap.train"
TEST_SPLITS = ("cmap.test", "ycb_novel.test")


@dataclasses.dataclass(frozen=True)
class DataConfig:
    """Training-set generation. Duplicate thresholds: two grasps are near-duplicates when the
    wrists are within ``dup_trans`` m and ``dup_rot`` rad and every joint within ``dup_joint`` rad."""
    n_candidates: int = 512            # synthesised per round and pair (one batch)
    max_rounds: int = 4                # rounds per pair until min_per_pair successes
    min_per_pair: int = 100
    max_per_pair: int = 150            # kept per pair (most diverse first: greedy order)
    dup_trans: float = 0.01
    dup_rot: float = 0.15
    dup_joint: float = 0.15
    seed: int = 0
    synth: synth_lib.SynthConfig = synth_lib.SynthConfig()


@dataclasses.dataclass(frozen=True)
class PriorConfig:
    """Contact prior: a hand surface point is in near-contact when within ``near_dist`` m of the
    object surface; frequencies are normalised by their maximum; alpha floors the weights."""
    near_dist: float = 0.005
    n_surface_points: int = 8192
    alpha: float = 0.1
    seed: int = 0


@dataclasses.dataclass(frozen=True)
class BaselineConfig:
    n_per_object: int = 100
    seeds: tuple[int, ...] = (0, 1, 2)
    synth: synth_lib.SynthConfig = synth_lib.SynthConfig()


# ----------------------------------------------------------------------------- helpers

def seen_hands() -> list[str]:
    return list(assets.load_splits()["hands"]["seen"])


def _check_training_inputs(hands: list[str], objects: list[str]):
    splits = assets.load_splits()
    unseen = set(splits["hands"]["unseen"])
    bad = [h for h in hands if h in unseen]
    if bad:
        raise ValueError(f"hands {bad} are unseen hands: they are never used for training data "
                         "or priors; pass seen hands only")
    test = {o for s in TEST_SPLITS for o in assets.split_objects(s)}
    bad = [o for o in objects if o in test]
    if bad:
        raise ValueError(f"objects {bad} belong to a test split; training data uses "
                         f"{TRAIN_SPLIT} objects only")


def _npz_bytes(**arrays) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def stable_seed(*parts) -> int:
    """A 31-bit seed from names and numbers (independent of the order pairs are run in)."""
    return zlib.crc32("|".join(map(str, parts)).encode()) & 0x7FFFFFFF


def object_geometry(name: str, cfg: synth_lib.SynthConfig):
    """(ObjectMesh, ObjectGeometry) of a benchmark object or mesh path."""
    from . import objects
    obj = objects.load_object(name)
    pts, _ = objects.surface_samples(obj, cfg.n_sdf_samples, seed=0)
    return obj, synth_lib.object_geometry(pts, objects.convex_decomposition(obj), cfg)


def _rotations(q: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation
    return Rotation.from_euler("XYZ", q[:, 3:6]).as_matrix()


def near_duplicate_keep(q: np.ndarray, cfg: DataConfig) -> np.ndarray:
    """Greedy filter: indices [M] of grasps q [N,Q] (in order) with no earlier kept near-duplicate."""
    if len(q) == 0:
        return np.zeros(0, np.int64)
    rot = _rotations(q)
    keep: list[int] = []
    for i in range(len(q)):
        if keep:
            k = np.asarray(keep)
            dt = np.linalg.norm(q[k, :3] - q[i, :3], axis=1)
            cos = (np.einsum("kij,ij->k", rot[k], rot[i]) - 1) / 2
            dr = np.arccos(np.clip(cos, -1, 1))
            dj = np.abs(q[k, 6:] - q[i, 6:]).max(1) if q.shape[1] > 6 else np.zeros(len(k))
            if np.any((dt < cfg.dup_trans) & (dr < cfg.dup_rot) & (dj < cfg.dup_joint)):
                continue
        keep.append(i)
    return np.asarray(keep, np.int64)


def joint_diversity(q: np.ndarray) -> float:
    """Std of each hand joint over grasps q [N,Q], averaged over joints (radians)."""
    return float(np.std(q[:, 6:], axis=0).mean()) if len(q) > 1 else float("nan")


# ----------------------------------------------------------------------------- data

def pair_path(out: Path, hand: str, obj: str) -> Path:
    return Path(out) / hand / f"{obj}.npz"


def make_pair(hand, obj_name: str, cfg: DataConfig, synth_fn, hg, out: Path,
              backend: str = "auto") -> dict:
    """Synthesise, judge and store the grasps of one (hand, object) pair. Returns its stats."""
    import jax
    from . import sim
    obj, og = object_geometry(obj_name, cfg.synth)
    scene = sim.make_scene(hand, obj)
    qs, res, seeds, rounds = [], [], [], 0
    t_synth = t_sim = 0.0
    n_ok = 0
    while rounds < cfg.max_rounds and n_ok < cfg.min_per_pair:
        seed = stable_seed(cfg.seed, hand.name, obj_name, rounds)
        t0 = time.time()
        r = synth_fn(hand.mjx_model, hg, og, jax.random.split(jax.random.key(seed), cfg.n_candidates))
        q = np.asarray(jax.block_until_ready(r.q))
        t_synth += time.time() - t0
        t0 = time.time()
        s = sim.evaluate(scene, None, q, backend=backend)
        t_sim += time.time() - t0
        terms = {k: np.asarray(v) for k, v in r.terms.items()}
        qs.append(q)
        res.append(dict(success=s.success, displacement=s.displacement, contact_count=s.contact_count,
                        penetration=s.penetration, energy=np.asarray(r.energy),
                        **{f"e_{k}": v for k, v in terms.items()}))
        seeds.append(np.full(len(q), seed, np.int64))
        n_ok += int(s.success.sum())
        rounds += 1
    q = np.concatenate(qs)
    fields = {k: np.concatenate([r[k] for r in res]) for k in res[0]}
    seed = np.concatenate(seeds)
    ok = np.nonzero(fields["success"])[0]
    # Lowest energy first, so the greedy filter keeps the better of two near-duplicates.
    ok = ok[np.argsort(fields["energy"][ok], kind="stable")]
    keep = ok[near_duplicate_keep(q[ok], cfg)][:cfg.max_per_pair]
    stats = dict(hand=hand.name, object=obj_name, n_candidates=int(len(q)), n_success=int(len(ok)),
                 n_kept=int(len(keep)), n_duplicates=int(len(ok) - len(near_duplicate_keep(q[ok], cfg))),
                 synth_seconds=round(t_synth, 2), sim_seconds=round(t_sim, 2), rounds=rounds,
                 diversity=joint_diversity(q[keep]),
                 success_rate=float(len(ok) / len(q)))
    arrays = dict(q=q[keep].astype(np.float32), seed=seed[keep],
                  joint_names=np.asarray(hand.joint_names), hand=np.asarray(hand.name),
                  object=np.asarray(obj_name), stats=np.asarray(json.dumps(stats)),
                  config=np.asarray(json.dumps(dataclasses.asdict(cfg))),
                  **{k: v[keep] for k, v in fields.items()})
    atomic_write(pair_path(out, hand.name, obj_name), _npz_bytes(**arrays))
    return stats


def make_data(hand_names: list[str] | None = None, object_names: list[str] | None = None,
              cfg: DataConfig = DataConfig(), out: Path = GRASPS_DIR, backend: str = "auto",
              max_minutes: float | None = None) -> list[dict]:
    """Run ``make_pair`` for every pair not yet on disk; stop starting pairs after max_minutes."""
    from tqdm import tqdm
    from . import hands as hands_lib
    hand_names = hand_names or seen_hands()
    object_names = object_names or assets.split_objects(TRAIN_SPLIT)
    _check_training_inputs(hand_names, object_names)
    t_start = time.time()
    done = []
    for hn in hand_names:
        todo = [o for o in object_names if not pair_path(out, hn, o).is_file()]
        if not todo:
            print(f"{hn}: all {len(object_names)} pairs done", flush=True)
            continue
        hand = hands_lib.load_hand(hn)
        hg = synth_lib.hand_geometry(hand, cfg.synth)
        fn = synth_lib.make_synth_fn(hand, cfg.synth)
        bar = tqdm(todo, desc=hn, unit="pair")
        for o in bar:
            if max_minutes is not None and time.time() - t_start > 60 * max_minutes:
                print(f"time limit of {max_minutes} min reached; rerun to resume", flush=True)
                return done
            st = make_pair(hand, o, cfg, fn, hg, out, backend)
            done.append(st)
            bar.set_postfix(obj=o.split("+")[-1], ok=f"{st['n_success']}/{st['n_candidates']}",
                            kept=st["n_kept"], synth_s=st["synth_seconds"], sim_s=st["sim_seconds"])
            tqdm.write(json.dumps(st))
    return done


def load_grasps(hand: str, out: Path = GRASPS_DIR) -> dict:
    """All stored grasps of a hand: dict(q [N,Q], object [N] names, ...) and per-pair stats."""
    files = sorted((Path(out) / hand).glob("*.npz"))
    if not files:
        raise FileNotFoundError(f"no grasps of hand {hand!r} under {out}; run "
                                "`python -m mango_jax.graspdata data`")
    qs, objs, stats = [], [], []
    for f in files:
        z = np.load(f)
        qs.append(z["q"])
        objs += [str(z["object"])] * len(z["q"])
        stats.append(json.loads(str(z["stats"])))
    return dict(q=np.concatenate(qs), object=np.asarray(objs), stats=stats)


# ----------------------------------------------------------------------------- priors

def hand_surface_points(hand, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Area-uniform points on the hand's link meshes in body frames: (body [M], local [M,3])."""
    import trimesh
    from scipy.spatial.transform import Rotation
    from . import hands as hands_lib
    from .urdf import link_surface, read_urdf
    urdf = hands_lib._urdf_dir(hand.path, hand.meta) / Path(hand.meta["urdf"]).name
    tree = read_urdf(urdf)
    verts, faces, fbody, off = [], [], [], 0
    for name, info in hand.meta["links"].items():
        surf = link_surface(tree.links[name])
        if surf is None:
            continue
        t = np.eye(4)
        t[:3, :3] = Rotation.from_quat(np.roll(info["quat"], -1)).as_matrix()
        t[:3, 3] = info["pos"]
        m = surf.copy().apply_transform(t)
        verts.append(m.vertices)
        faces.append(m.faces + off)
        fbody.append(np.full(len(m.faces), hand.mj_model.body(info["body"]).id))
        off += len(m.vertices)
    mesh = trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=False)
    pts, fid = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return np.concatenate(fbody)[fid].astype(np.int32), pts.astype(np.float32)


def contact_prior(hand, cfg: PriorConfig = PriorConfig(), grasps_dir: Path = GRASPS_DIR,
                  synth_cfg: synth_lib.SynthConfig = synth_lib.SynthConfig()) -> dict:
    """Near-contact frequency of hand surface points over the hand's training grasps, carried
    to keypoints: each surface point is assigned to the nearest keypoint of its own body (body
    frame) and a keypoint takes the mean frequency of its points (of the nearest point if it
    has none). Returns dict(c [K] in [0,1], w [K], freq [M], body [M], local [M,3], n_grasps)."""
    import jax
    import jax.numpy as jnp
    from scipy.spatial import cKDTree
    from . import kinematics
    _check_training_inputs([hand.name], [])
    g = load_grasps(hand.name, grasps_dir)
    if len(g["q"]) == 0:
        raise ValueError(f"hand {hand.name!r} has no stored grasps under {grasps_dir}; run "
                         "`python -m mango_jax.graspdata data` first")
    _check_training_inputs([], sorted(set(g["object"])))
    body, local = hand_surface_points(hand, cfg.n_surface_points, cfg.seed)
    pts_kp = kinematics.Keypoints(local=jnp.asarray(local), normal=jnp.zeros_like(jnp.asarray(local)),
                                  body=jnp.asarray(body))
    world = jax.jit(jax.vmap(lambda q: kinematics.keypoints_world(hand.mjx_model, pts_kp, q)))
    near_sdf = jax.jit(jax.vmap(synth_lib.sdf, in_axes=(None, 0)))
    count = np.zeros(len(body))
    for name in sorted(set(g["object"])):
        _, og = object_geometry(name, synth_cfg)
        q = g["q"][g["object"] == name]
        for i in range(0, len(q), 256):
            x = world(jnp.asarray(q[i:i + 256]))
            d = np.asarray(near_sdf(og, x))
            count += (np.abs(d) < cfg.near_dist).sum(0)
    freq = count / len(g["q"])
    kb = np.asarray(hand.keypoints.body)
    kl = np.asarray(hand.keypoints.local)
    c = np.zeros(len(kb))
    for b in np.unique(kb):
        ki = np.nonzero(kb == b)[0]
        pi = np.nonzero(body == b)[0]
        if len(pi) == 0:
            continue
        _, owner = cKDTree(kl[ki]).query(local[pi])
        _, nearest = cKDTree(local[pi]).query(kl[ki])
        for j, k in enumerate(ki):
            mine = pi[owner == j]
            c[k] = freq[mine].mean() if len(mine) else freq[pi[nearest[j]]]
    c = c / c.max() if c.max() > 0 else c
    w = (c + cfg.alpha) / np.mean(c + cfg.alpha)
    return dict(c=c.astype(np.float32), w=w.astype(np.float32), freq=freq, body=body, local=local,
                n_grasps=len(g["q"]))


def plot_prior(hand, c: np.ndarray, path: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from .synth import _keypoints_at, reference_poses
    pos, _ = _keypoints_at(hand.mj_model, hand, reference_poses(hand)[0])
    fig = plt.figure(figsize=(9, 4.5))
    for i, (el, az) in enumerate([(20, 30), (20, 210)]):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        sc = ax.scatter(*pos.T, c=c, cmap="viridis", vmin=0, vmax=1, s=14)
        ax.view_init(el, az)
        ax.set_box_aspect(np.ptp(pos, 0) + 1e-3)
        ax.set_axis_off()
    fig.colorbar(sc, ax=fig.axes, shrink=0.6, label="contact prior c")
    fig.suptitle(f"{hand.name}: keypoint contact prior (open pose)")
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write(path, buf.getvalue())


def make_priors(hand_names: list[str] | None = None, cfg: PriorConfig = PriorConfig(),
                grasps_dir: Path = GRASPS_DIR) -> dict:
    from . import hands as hands_lib
    out = {}
    for hn in hand_names or seen_hands():
        hand = hands_lib.load_hand(hn)
        p = contact_prior(hand, cfg, grasps_dir)
        buf = io.BytesIO()
        np.save(buf, p["c"])
        atomic_write(hand.path / "contact_prior.npy", buf.getvalue())
        plot_prior(hand, p["c"], RESULTS_DIR / f"contact_prior_{hn}.png")
        out[hn] = dict(n_grasps=p["n_grasps"], c_mean=float(p["c"].mean()),
                       frac_above_half=float((p["c"] > 0.5).mean()), w_max=float(p["w"].max()))
        print(hn, json.dumps(out[hn]), flush=True)
    return out


# ----------------------------------------------------------------------------- baseline

def baseline_object(hand, obj_name: str, cfg: BaselineConfig, synth_fn, hg,
                    backend: str = "auto") -> dict:
    """All seeds of one (hand, object) in one batch. Returns per-seed success, diversity input."""
    import jax
    from . import sim
    obj, og = object_geometry(obj_name, cfg.synth)
    keys = jax.numpy.concatenate([
        jax.random.split(jax.random.key(stable_seed("baseline", s, obj_name)), cfg.n_per_object)
        for s in cfg.seeds])
    t0 = time.time()
    r = synth_fn(hand.mjx_model, hg, og, keys)
    q = np.asarray(jax.block_until_ready(r.q))
    t_synth = time.time() - t0
    res = sim.evaluate(hand, obj, q, backend=backend)
    n = cfg.n_per_object
    return dict(success=[float(res.success[i * n:(i + 1) * n].mean()) for i in range(len(cfg.seeds))],
                q_success=[q[i * n:(i + 1) * n][res.success[i * n:(i + 1) * n]].tolist()
                           for i in range(len(cfg.seeds))],
                penetration_mm=[float(1e3 * res.penetration[i * n:(i + 1) * n].mean())
                                for i in range(len(cfg.seeds))],
                synth_seconds=t_synth, n=len(q))


def run_baseline(hand_names=None, splits=TEST_SPLITS, cfg: BaselineConfig = BaselineConfig(),
                 backend: str = "auto", max_minutes: float | None = None,
                 cache: Path = BASELINE_CACHE, objects_limit: int | None = None):
    from tqdm import tqdm
    from . import hands as hands_lib
    t_start = time.time()
    for hn in hand_names or seen_hands():
        hand = hg = fn = None
        for split in splits:
            objs = assets.split_objects(split)[:objects_limit]
            todo = [o for o in objs if not (cache / hn / split / f"{o}.json").is_file()]
            for o in tqdm(todo, desc=f"{hn} {split}", unit="obj"):
                if max_minutes is not None and time.time() - t_start > 60 * max_minutes:
                    print(f"time limit of {max_minutes} min reached; rerun to resume", flush=True)
                    return
                if hand is None:
                    hand = hands_lib.load_hand(hn)
                    hg = synth_lib.hand_geometry(hand, cfg.synth)
                    fn = synth_lib.make_synth_fn(hand, cfg.synth)
                r = baseline_object(hand, o, cfg, fn, hg, backend)
                atomic_write(cache / hn / split / f"{o}.json", json.dumps(r).encode())


def baseline_table(cache: Path = BASELINE_CACHE, hand_names=None, splits=TEST_SPLITS) -> dict:
    """Per (hand, split): success mean/std over seeds (%), diversity (rad), penetration (mm)."""
    out = {}
    for hn in hand_names or seen_hands():
        for split in splits:
            files = sorted((cache / hn / split).glob("*.json"))
            if not files:
                continue
            rs = [json.loads(f.read_text()) for f in files]
            per_seed = np.array([r["success"] for r in rs]).mean(0)  # mean over objects
            qs = [np.asarray(q) for r in rs for q in r["q_success"] if len(q)]
            div = joint_diversity(np.concatenate(qs)) if qs else float("nan")
            out[(hn, split)] = dict(mean=100 * per_seed.mean(), std=100 * per_seed.std(),
                                    per_seed=(100 * per_seed).tolist(), diversity=div,
                                    penetration_mm=float(np.mean([r["penetration_mm"] for r in rs])),
                                    n_objects=len(rs), n_expected=len(assets.split_objects(split)),
                                    synth_seconds=float(sum(r["synth_seconds"] for r in rs)))
    return out


# ----------------------------------------------------------------------------- report

def write_report(path: Path = REPORT, grasps_dir: Path = GRASPS_DIR, cache: Path = BASELINE_CACHE,
                 notes: str = "") -> str:
    hands_ = seen_hands()
    lines = ["# graspdata: training grasps, contact priors, optimisation baseline", "",
             "Written by `python -m mango_jax.graspdata report` from the stored files.", ""]
    lines += ["## Training grasp set (cmap.train, seen hands)", "",
              "| hand | pairs | candidates | sim success before filtering | near-duplicates dropped "
              "| kept | min kept per pair | diversity (rad) | synth GPU s | sim s |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    total = 0
    for hn in hands_:
        try:
            g = load_grasps(hn, grasps_dir)
        except FileNotFoundError:
            lines.append(f"| {hn} | 0 | - | - | - | - | - | - | - | - |")
            continue
        st = g["stats"]
        nc = sum(s["n_candidates"] for s in st)
        ns = sum(s["n_success"] for s in st)
        total += len(g["q"])
        lines.append(f"| {hn} | {len(st)} | {nc} | {100 * ns / max(nc, 1):.1f}% | "
                     f"{sum(s['n_duplicates'] for s in st)} | {len(g['q'])} | "
                     f"{min(s['n_kept'] for s in st)} | {joint_diversity(g['q']):.3f} | "
                     f"{sum(s['synth_seconds'] for s in st):.0f} | {sum(s['sim_seconds'] for s in st):.0f} |")
    lines += ["", f"Total grasps kept: {total} (target >= 14,000, >= 80 per pair).", ""]
    tab = baseline_table(cache)
    if tab:
        lines += ["## Optimisation baseline (Table I layout): simulation success (%), mean +- std over "
                  "3 seeds, 100 grasps per object", "",
                  "| Method | CMAP ShadowHand | CMAP Allegro | CMAP Barrett | CMAP Avg. | CMAP SharpaWave "
                  "| MGG ShadowHand | MGG Allegro | MGG Barrett | MGG Avg. | MGG SharpaWave |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        cells = []
        for split in TEST_SPLITS:
            seeds = []
            for hn in hands_:
                t = tab.get((hn, split))
                cells.append(f"{t['mean']:.2f} +- {t['std']:.2f}" if t else "-")
                if t:
                    seeds.append(t["per_seed"])
            if len(seeds) == len(hands_):
                avg = np.mean(np.asarray(seeds), 0)
                cells.append(f"{avg.mean():.2f} +- {avg.std():.2f}")
            else:
                cells.append("-")
            cells.append("-*")
        lines.append("| synth (DexGraspNet-style) | " + " | ".join(cells) + " |")
        lines += ["", "*optimisation-based: no unseen-hand transfer (as in the paper).", "",
                  "| hand | split | objects | diversity (rad) | penetration (mm, mean of per-grasp max) "
                  "| synth s |", "| --- | --- | --- | --- | --- | --- |"]
        for (hn, split), t in tab.items():
            lines.append(f"| {hn} | {split} | {t['n_objects']}/{t['n_expected']} | {t['diversity']:.3f} "
                         f"| {t['penetration_mm']:.2f} | {t['synth_seconds']:.0f} |")
    # Hand-written measurements below the marker survive regeneration.
    marker = "<!-- notes: kept by `graspdata report` -->"
    old = path.read_text() if path.is_file() else ""
    kept = old[old.index(marker):] if marker in old else marker + "\n"
    if notes:
        kept += "\n" + notes + "\n"
    text = "\n".join(lines) + "\n" + kept
    atomic_write(path, text.encode())
    return text


# ----------------------------------------------------------------------------- CLI

def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mango_jax.graspdata", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("data", help="synthesise and judge the training grasp set (resumable)")
    d.add_argument("--hands", nargs="*", default=None, help="default: the seen hands")
    d.add_argument("--objects", nargs="*", default=None, help=f"default: all of {TRAIN_SPLIT}")
    d.add_argument("--out", default=str(GRASPS_DIR))
    d.add_argument("--n-candidates", type=int, default=DataConfig.n_candidates)
    d.add_argument("--n-iter", type=int, default=synth_lib.SynthConfig.n_iter)
    d.add_argument("--backend", default="auto", choices=["auto", "mjx", "c"])
    d.add_argument("--max-minutes", type=float, default=None,
                   help="start no new pair after this long (the next run resumes)")
    pr = sub.add_parser("priors", help="contact priors of the seen hands from their grasps")
    pr.add_argument("--hands", nargs="*", default=None)
    b = sub.add_parser("baseline", help="the synthesiser on the test splits (resumable)")
    b.add_argument("--hands", nargs="*", default=None)
    b.add_argument("--splits", nargs="*", default=list(TEST_SPLITS))
    b.add_argument("--n-iter", type=int, default=synth_lib.SynthConfig.n_iter)
    b.add_argument("--backend", default="auto", choices=["auto", "mjx", "c"])
    b.add_argument("--max-minutes", type=float, default=None)
    sub.add_parser("report", help=f"write {REPORT.relative_to(REPO_ROOT)}")
    a = p.parse_args(argv)
    try:
        if a.cmd == "data":
            sc = synth_lib.SynthConfig(n_iter=a.n_iter)
            cfg = DataConfig(n_candidates=a.n_candidates, synth=sc)
            print("config:", json.dumps(dataclasses.asdict(cfg)), flush=True)
            make_data(a.hands, a.objects, cfg, Path(a.out), a.backend, a.max_minutes)
            write_report(grasps_dir=Path(a.out))
        elif a.cmd == "priors":
            make_priors(a.hands)
        elif a.cmd == "baseline":
            cfg = BaselineConfig(synth=synth_lib.SynthConfig(n_iter=a.n_iter))
            print("config:", json.dumps(dataclasses.asdict(cfg)), flush=True)
            run_baseline(a.hands, tuple(a.splits), cfg, a.backend, a.max_minutes)
            write_report()
        else:
            print(write_report())
    except (ValueError, KeyError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
