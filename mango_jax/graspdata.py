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
import itertools
import json
import math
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
# Every judged candidate (small; committed): the resume state, and what the report's stats and
# any later round are computed from.
CANDIDATES_DIR = RESULTS_DIR / "graspdata_candidates"
REPORT = RESULTS_DIR / "graspdata.md"
TRAIN_SPLIT = "cmap.train"
TEST_SPLITS = ("cmap.test", "ycb_novel.test")


@dataclasses.dataclass(frozen=True)
class DataConfig:
    """Training-set generation. Duplicate thresholds: two grasps are near-duplicates when the
    wrists are within ``dup_trans`` m and ``dup_rot`` rad and every joint within ``dup_joint`` rad."""
    n_candidates: int = 256            # synthesised per round and pair
    max_rounds: int = 16               # rounds per pair until min_per_pair successes
    min_per_pair: int = 100
    max_per_pair: int = 150            # kept per pair (lowest energy first, duplicates dropped)
    objects_per_call: int = 16         # objects synthesised together in one accelerator call
    prefilter_dist: float = 0.0        # > 0: skip simulating candidates with contacts this far (m)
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
    hulls = objects.convex_decomposition(obj)
    if cfg.object_surface == "hulls":
        pts = synth_lib.hull_surface_points(hulls, cfg.n_sdf_samples, seed=0)
    elif cfg.object_surface == "mesh":
        pts, _ = objects.surface_samples(obj, cfg.n_sdf_samples, seed=0)
    else:
        raise ValueError(f"SynthConfig.object_surface={cfg.object_surface!r}; valid: 'hulls', 'mesh'")
    return obj, synth_lib.object_geometry(pts, hulls, cfg)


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


def candidate_path(cand: Path, hand: str, obj: str, rnd: int) -> Path:
    return Path(cand) / hand / f"{obj}.r{rnd}.npz"


def sim_signature(cfg=None) -> str:
    """The simulation setting a judgement was made under (JSON of SimConfig without the
    batching fields, and the library's protocol version). Labels judged under another setting
    are stale and are judged again."""
    from . import sim
    d = dataclasses.asdict(cfg or sim.SimConfig())
    for k in ("chunk", "c_chunk"):
        d.pop(k)
    d["protocol_version"] = sim.PROTOCOL_VERSION
    return json.dumps(d, sort_keys=True)


def is_judged(z: dict, signature: str | None = None) -> bool:
    """A candidate file's labels exist and were made under the current (or given) setting."""
    return "success" in z and str(z.get("sim_config", "")) == (signature or sim_signature())


def _load_npz(path: Path) -> dict:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def synth_objects(hand, names: list[str], keys_of, paths: list[Path], synth_cfg, fn, hg,
                  objects_per_call: int, on_written=None, deadline: float | None = None) -> bool:
    """Synthesise candidates for several objects per accelerator call and write one file each.

    names: objects, repeats allowed (jobs whose path exists are skipped); keys_of(i) -> (seed []
    or [B], keys [B]) of job i; paths[i]: the candidate file of job i; fn: ``make_synth_fn(hand,
    cfg, over_objects=True)``.
    The last chunk is padded with repeats so every call has the same shape (one compile).
    on_written(i) is called after file i is written (the caller judges it meanwhile).
    Returns False when the deadline (time.time() value) stopped it early.
    """
    import jax
    todo = [i for i, pth in enumerate(paths) if not pth.is_file()]
    chunks = [todo[s:s + objects_per_call] for s in range(0, len(todo), objects_per_call)]

    def dispatch(idx):
        # JAX dispatch is asynchronous: the host builds the next chunk's geometry meanwhile.
        pad = idx + [idx[-1]] * (objects_per_call - len(idx))
        geo = {}                # one SDF grid per object, however many of its rounds are here
        for i in idx:
            if names[i] not in geo:
                geo[names[i]] = object_geometry(names[i], synth_cfg)[1]
        ogs = [geo[names[i]] for i in pad]
        seeds_keys = [keys_of(i) for i in pad]
        keys = jax.numpy.stack([k for _, k in seeds_keys])
        return idx, seeds_keys, time.time(), fn(hand.mjx_model, hg, synth_lib.stack_objects(ogs), keys)

    nxt = dispatch(chunks[0]) if chunks else None
    for c in range(len(chunks)):
        idx, seeds_keys, t0, r = nxt
        stop = deadline is not None and time.time() > deadline
        nxt = dispatch(chunks[c + 1]) if c + 1 < len(chunks) and not stop else None
        r = jax.tree_util.tree_map(np.asarray, jax.block_until_ready(r))
        dt = (time.time() - t0) / len(idx)   # wall time of the call (the first includes compilation)
        for j, i in enumerate(idx):
            n = r.q.shape[1]
            arrays = dict(q=r.q[j].astype(np.float32), contacts=r.contacts[j], energy=r.energy[j],
                          accept_rate=r.accept_rate[j],
                          seed=np.broadcast_to(np.asarray(seeds_keys[j][0], np.int64), (n,)).copy(),
                          key_index=np.arange(n), synth_seconds=np.asarray(dt),
                          **{f"e_{k}": v[j] for k, v in r.terms.items()})
            atomic_write(paths[i], _npz_bytes(**arrays))
            if on_written is not None:
                on_written(i)
        if nxt is None and c + 1 < len(chunks):
            return False
    return True


def judge_file(path: Path, scene, backend: str = "auto", prefilter_dist: float = 0.0,
               nthread: int | None = None) -> dict:
    """Add simulation results to a candidate file (rewritten atomically); no-op when present
    and made under the scene's setting (labels of another setting are replaced).

    prefilter_dist > 0: candidates whose contacts end farther than this from the surface are
    counted as failures without being simulated (``simulated`` says which were)."""
    from . import sim
    z = _load_npz(path)
    sig = sim_signature(scene.cfg if scene is not None else None)
    if is_judged(z, sig):
        return z
    q = z["q"]
    run = (z["e_max_contact_dist"] <= prefilter_dist) if prefilter_dist > 0 else np.ones(len(q), bool)
    n = len(q)
    out = dict(success=np.zeros(n, bool), displacement=np.full(n, np.inf, np.float32),
               contact_count=np.zeros(n, np.int32), penetration=np.full(n, np.nan, np.float32),
               diverged=np.zeros(n, bool))
    t0 = time.time()
    if run.any():
        r = sim.evaluate(scene, None, q[run], backend=backend, nthread=nthread)
        for k in out:
            out[k][run] = getattr(r, k)
    z.update(out, simulated=run, sim_seconds=np.asarray(time.time() - t0), sim_config=np.asarray(sig))
    atomic_write(path, _npz_bytes(**z))
    return z


def _judged_rounds(cand: Path, hand: str, obj: str) -> list[dict]:
    out, r, sig = [], 0, sim_signature()
    while (p := candidate_path(cand, hand, obj, r)).is_file():
        z = _load_npz(p)
        if not is_judged(z, sig):
            break
        out.append(z)
        r += 1
    return out


def rounds_ahead(n_ok: int, n_judged_rounds: int, cfg: DataConfig) -> int:
    """Rounds to synthesise now for a pair with n_ok successes in n_judged_rounds judged rounds:
    as many as its success rate so far says it needs to reach ``min_per_pair`` (at least one,
    at most the rounds left). Synthesising them in one go, instead of one round per
    synthesise-judge trip, matters on hosts where the accelerator and the judge are apart.
    Round seeds depend only on (hand, object, round), so the candidates are the same either way."""
    left = cfg.max_rounds - n_judged_rounds
    if n_judged_rounds == 0 or left <= 0:
        return min(1, max(left, 0))
    rate = max(n_ok, 1) / (n_judged_rounds * cfg.n_candidates)   # >= 1 success: no division by 0
    return int(np.clip(math.ceil((cfg.min_per_pair - n_ok) / (rate * cfg.n_candidates)), 1, left))


def finalize_pair(hand, obj_name: str, cfg: DataConfig, cand: Path, out: Path) -> dict:
    """Keep the diverse successes of every judged round of one pair; write the pair file."""
    rounds = _judged_rounds(cand, hand.name, obj_name)
    if not rounds:
        raise FileNotFoundError(f"no judged candidates of {hand.name}/{obj_name} under {cand}")
    skip = ("synth_seconds", "sim_seconds", "sim_config")
    f = {k: np.concatenate([z[k] for z in rounds]) for k in rounds[0] if k not in skip}
    q = f["q"]
    ok = np.nonzero(f["success"])[0]
    # Lowest energy first, so the greedy filter keeps the better of two near-duplicates.
    ok = ok[np.argsort(f["energy"][ok], kind="stable")]
    uniq = ok[near_duplicate_keep(q[ok], cfg)]
    keep = uniq[:cfg.max_per_pair]
    stats = dict(hand=hand.name, object=obj_name, n_candidates=int(len(q)), n_success=int(len(ok)),
                 n_simulated=int(f["simulated"].sum()), n_kept=int(len(keep)),
                 n_duplicates=int(len(ok) - len(uniq)), rounds=len(rounds),
                 synth_seconds=round(float(sum(z["synth_seconds"] for z in rounds)), 2),
                 sim_seconds=round(float(sum(z["sim_seconds"] for z in rounds)), 2),
                 diversity=joint_diversity(q[keep]), success_rate=float(len(ok) / len(q)))
    arrays = dict(joint_names=np.asarray(hand.joint_names), hand=np.asarray(hand.name),
                  object=np.asarray(obj_name), stats=np.asarray(json.dumps(stats)),
                  config=np.asarray(json.dumps(dataclasses.asdict(cfg))),
                  sim_config=np.asarray(sim_signature()),
                  **{k: v[keep] for k, v in f.items() if k != "simulated"})
    arrays["q"] = arrays["q"].astype(np.float32)
    atomic_write(pair_path(out, hand.name, obj_name), _npz_bytes(**arrays))
    return stats


class _Judge:
    """Judges candidate files on a worker thread while the accelerator synthesises the next
    chunk (MuJoCo C releases the GIL), so synthesis and simulation overlap."""

    def __init__(self, hand, backend: str, prefilter: float, nthread: int | None):
        from concurrent.futures import ThreadPoolExecutor
        self.hand, self.backend, self.prefilter, self.nthread = hand, backend, prefilter, nthread
        self.pool = ThreadPoolExecutor(1)
        self.futures = []

    def submit(self, obj_name: str, path: Path):
        self.futures.append(self.pool.submit(self._run, obj_name, path))

    def _run(self, obj_name, path):
        from . import sim
        return obj_name, judge_file(path, sim.make_scene(self.hand, obj_name), self.backend,
                                    self.prefilter, self.nthread)

    def results(self):
        for fut in self.futures:
            yield fut.result()
        self.futures = []


def _pair_open(out: Path, hand: str, obj: str, cfg: DataConfig) -> bool:
    """A pair still needs work: no pair file, one judged under another simulation setting, or
    one finalised short of ``min_per_pair`` successes with rounds left (e.g. judged on a CPU
    host); its candidates are reused."""
    p = pair_path(out, hand, obj)
    if not p.is_file():
        return True
    with np.load(p) as z:
        st = json.loads(str(z["stats"]))
        stale = "sim_config" not in z.files or str(z["sim_config"]) != sim_signature()
    if stale:
        return True
    return st["n_success"] < cfg.min_per_pair and st["rounds"] < cfg.max_rounds


def make_data(hand_names: list[str] | None = None, object_names: list[str] | None = None,
              cfg: DataConfig = DataConfig(), out: Path = GRASPS_DIR, backend: str = "auto",
              max_minutes: float | None = None, cand: Path = CANDIDATES_DIR,
              phase: str = "all", nthread: int | None = None) -> list[dict]:
    """Generate the training set, round by round over all pending pairs of a hand.

    Round r synthesises ``n_candidates`` per pair still short of ``min_per_pair`` successes
    (``objects_per_call`` objects per accelerator call) into ``cand/<hand>/<obj>.r<r>.npz``,
    together with the further rounds its success rate says it needs (``rounds_ahead``),
    judges them with the simulation test, and after the last round every pair's diverse
    successes go to ``out/<hand>/<obj>.npz``. Every file is written atomically and existing
    ones are reused, so an interrupted run resumes. phase: 'synth' (candidates only, e.g. on
    a GPU host), 'judge' (simulate and finalise existing candidates) or 'all'.
    """
    from tqdm import tqdm
    from . import hands as hands_lib
    import jax
    if phase not in ("all", "synth", "judge"):
        raise ValueError(f"phase={phase!r}; valid: 'all', 'synth', 'judge'")
    hand_names = hand_names or seen_hands()
    object_names = object_names or assets.split_objects(TRAIN_SPLIT)
    _check_training_inputs(hand_names, object_names)
    deadline = None if max_minutes is None else time.time() + 60 * max_minutes
    done = []
    for hn in hand_names:
        pending = [o for o in object_names if _pair_open(out, hn, o, cfg)]
        if not pending:
            print(f"{hn}: all {len(object_names)} pairs done", flush=True)
            continue
        hand = hands_lib.load_hand(hn)
        hg = fn = None
        judge = _Judge(hand, backend, cfg.prefilter_dist, nthread)
        n_ok = {o: 0 for o in pending}
        for rnd in range(cfg.max_rounds):
            jobs = []           # (object, round): this round of every short pair, and the
            for o in pending:   # rounds ahead its success rate so far says it will need
                judged = _judged_rounds(cand, hn, o)
                n_ok[o] = sum(int(z["success"].sum()) for z in judged)
                if len(judged) != rnd or n_ok[o] >= cfg.min_per_pair:
                    continue        # done with this round, enough successes, or unjudged
                if phase == "judge":    # every round synthesised so far, in order
                    rs = list(itertools.takewhile(lambda r: candidate_path(cand, hn, o, r).is_file(),
                                                  range(rnd, cfg.max_rounds)))
                else:
                    rs = range(rnd, rnd + rounds_ahead(n_ok[o], rnd, cfg))
                jobs += [(o, r) for r in rs]
            if not jobs:
                continue        # pairs may be at a later round (e.g. judged elsewhere)
            jobs.sort(key=lambda j: j[1])   # round by round: a time limit cuts the far rounds
            names = [o for o, _ in jobs]
            paths = [candidate_path(cand, hn, o, r) for o, r in jobs]
            bar = tqdm(total=len(jobs), desc=f"{hn} round {rnd}", unit="file")
            if phase != "judge":
                if hg is None:
                    hg = synth_lib.hand_geometry(hand, cfg.synth)
                    fn = synth_lib.make_synth_fn(hand, cfg.synth, over_objects=True)
                def keys_of(i):
                    sd = stable_seed(cfg.seed, hn, *jobs[i])
                    return sd, jax.random.split(jax.random.key(sd), cfg.n_candidates)
                on_written = ((lambda i: judge.submit(names[i], paths[i])) if phase == "all"
                              else (lambda i: bar.update()))
                for i, pth in enumerate(paths):   # already synthesised: judge now
                    if pth.is_file() and phase == "all":
                        judge.submit(names[i], pth)
                finished = synth_objects(hand, names, keys_of, paths, cfg.synth, fn, hg,
                                         cfg.objects_per_call, on_written, deadline)
            else:
                for i, pth in enumerate(paths):
                    judge.submit(names[i], pth)
                finished = True
            for o, z in judge.results():
                n_ok[o] = sum(int(zz["success"].sum()) for zz in _judged_rounds(cand, hn, o))
                bar.update()
                bar.set_postfix(obj=o.split("+")[-1], ok=f"{int(z['success'].sum())}/{len(z['q'])}")
            bar.close()
            if not finished:
                print("time limit reached; rerun to resume", flush=True)
                return done
            if phase == "synth":
                break           # later rounds depend on the judgement
        if phase == "synth":
            continue
        for o in pending:
            judged = _judged_rounds(cand, hn, o)
            # 'judge' finalises with what was synthesised (no accelerator for more rounds); a
            # later 'all' run reopens pairs left short (see _pair_open).
            complete = len(judged) == cfg.max_rounds or n_ok[o] >= cfg.min_per_pair
            unjudged = candidate_path(cand, hn, o, len(judged)).is_file()
            if judged and (complete or (phase == "judge" and not unjudged)):
                st = finalize_pair(hand, o, cfg, cand, out)
                done.append(st)
                tqdm.write(json.dumps(st))
    return done


def load_grasps(hand: str, out: Path = GRASPS_DIR) -> dict:
    """All stored grasps of a hand: dict(q [N,Q], object [N] names, penetration [N] (m, the
    simulation test's deepest hand-object penetration at q)) and per-pair stats."""
    files = sorted((Path(out) / hand).glob("*.npz"))
    if not files:
        raise FileNotFoundError(f"no grasps of hand {hand!r} under {out}; run "
                                "`python -m mango_jax.graspdata data`")
    qs, objs, pen, stats = [], [], [], []
    for f in files:
        z = np.load(f)
        qs.append(z["q"])
        pen.append(z["penetration"])
        objs += [str(z["object"])] * len(z["q"])
        stats.append(json.loads(str(z["stats"])))
    return dict(q=np.concatenate(qs), object=np.asarray(objs), penetration=np.concatenate(pen),
                stats=stats)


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
    model = hand.mjx_model      # built outside the trace (a cached property)
    world = jax.jit(jax.vmap(lambda q: kinematics.keypoints_world(model, pts_kp, q)))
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

def baseline_summary(z: dict, cfg: BaselineConfig) -> dict:
    """Per-seed success, successful q (diversity input) and penetration of one judged object."""
    n, q, ok = cfg.n_per_object, z["q"], z["success"]
    sl = [slice(i * n, (i + 1) * n) for i in range(len(cfg.seeds))]
    return dict(success=[float(ok[s].mean()) for s in sl],
                q_success=[q[s][ok[s]].tolist() for s in sl],
                penetration_mm=[float(1e3 * np.nanmean(z["penetration"][s])) for s in sl],
                synth_seconds=float(z["synth_seconds"]), sim_seconds=float(z["sim_seconds"]),
                n=int(len(q)), sim_config=str(z["sim_config"]))


def run_baseline(hand_names=None, splits=TEST_SPLITS, cfg: BaselineConfig = BaselineConfig(),
                 backend: str = "auto", max_minutes: float | None = None,
                 cache: Path = BASELINE_CACHE, objects_limit: int | None = None,
                 cand: Path = CANDIDATES_DIR / "baseline", objects_per_call: int = 8,
                 nthread: int | None = None, phase: str = "all"):
    """The synthesiser as a method: every seed's n_per_object grasps per test object, judged.

    Candidates go to ``cand/<hand>/<split>/<obj>.npz`` (synthesised ``objects_per_call`` objects
    per call, judged on a worker thread meanwhile), summaries to ``cache/<hand>/<split>/<obj>.json``.
    """
    from tqdm import tqdm
    import jax
    from . import hands as hands_lib
    if phase not in ("all", "synth", "judge"):
        raise ValueError(f"phase={phase!r}; valid: 'all', 'synth', 'judge'")
    deadline = None if max_minutes is None else time.time() + 60 * max_minutes

    def keys_of(o):
        keys = [jax.random.split(jax.random.key(stable_seed("baseline", s, o)), cfg.n_per_object)
                for s in cfg.seeds]
        return np.repeat(np.asarray(cfg.seeds, np.int64), cfg.n_per_object), jax.numpy.concatenate(keys)

    sig = sim_signature()
    for hn in hand_names or seen_hands():
        names, paths, outs = [], [], []
        for split in splits:
            for o in assets.split_objects(split)[:objects_limit]:
                done = cache / hn / split / f"{o}.json"
                if not (done.is_file() and json.loads(done.read_text()).get("sim_config") == sig):
                    names.append(o)
                    paths.append(Path(cand) / hn / split / f"{o}.npz")
                    outs.append(cache / hn / split / f"{o}.json")
        if not names:
            continue
        hand = hands_lib.load_hand(hn)
        judge = _Judge(hand, backend, 0.0, nthread)
        bar = tqdm(total=len(names), desc=f"{hn} baseline", unit="obj")

        def collect():
            for i, (o, z) in zip(pending, judge.results()):
                atomic_write(outs[i], json.dumps(baseline_summary(z, cfg)).encode())
                bar.update()
                bar.set_postfix(obj=o.split("+")[-1], ok=f"{int(z['success'].sum())}/{len(z['q'])}")
            pending.clear()

        pending: list[int] = []

        def submit(i):
            if phase != "synth":
                pending.append(i)
                judge.submit(names[i], paths[i])
            else:
                bar.update()
        for i, pth in enumerate(paths):
            if pth.is_file():
                submit(i)
        finished = True
        if phase != "judge":
            hg = synth_lib.hand_geometry(hand, cfg.synth)
            fn = synth_lib.make_synth_fn(hand, cfg.synth, over_objects=True)
            finished = synth_objects(hand, names, lambda i: keys_of(names[i]), paths, cfg.synth,
                                     fn, hg, objects_per_call, submit, deadline)
        collect()
        bar.close()
        if not finished:
            print("time limit reached; rerun to resume", flush=True)
            return


def baseline_table(cache: Path = BASELINE_CACHE, hand_names=None, splits=TEST_SPLITS) -> dict:
    """Per (hand, split): success mean/std over seeds (%), diversity (rad), penetration (mm)."""
    out, sig = {}, sim_signature()
    for hn in hand_names or seen_hands():
        for split in splits:
            files = sorted((cache / hn / split).glob("*.json"))
            if not files:
                continue
            rs = [r for r in (json.loads(f.read_text()) for f in files)
                  if r.get("sim_config") == sig]   # stale labels are not results
            if not rs:
                continue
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
              "| kept | min kept per pair | pairs with >= 80 kept | diversity (rad) "
              "| sim penetration at q, mean / p95 (mm) | synth s | sim s |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    total = 0
    for hn in hands_:
        try:
            g = load_grasps(hn, grasps_dir)
        except FileNotFoundError:
            lines.append(f"| {hn} | 0 | - | - | - | - | - | - | - | - | - | - |")
            continue
        st = g["stats"]
        nc = sum(s["n_candidates"] for s in st)
        ns = sum(s["n_success"] for s in st)
        total += len(g["q"])
        lines.append(f"| {hn} | {len(st)} | {nc} | {100 * ns / max(nc, 1):.1f}% | "
                     f"{sum(s['n_duplicates'] for s in st)} | {len(g['q'])} | "
                     f"{min(s['n_kept'] for s in st)} | {sum(s['n_kept'] >= 80 for s in st)} | "
                     f"{joint_diversity(g['q']):.3f} | {1e3 * np.nanmean(g['penetration']):.2f} / "
                     f"{1e3 * np.nanpercentile(g['penetration'], 95):.1f} | "
                     f"{sum(s['synth_seconds'] for s in st):.0f} | {sum(s['sim_seconds'] for s in st):.0f} |")
    n_train = len(assets.split_objects(TRAIN_SPLIT))
    lines += ["", f"Total grasps kept: {total} (target >= 14,000, >= 80 per pair; {len(hands_)} hands x "
              f"{n_train} objects = {len(hands_) * n_train} pairs).", "",
              "Per pair (kept / candidates):", ""]
    for hn in hands_:
        try:
            st = load_grasps(hn, grasps_dir)["stats"]
        except FileNotFoundError:
            continue
        lines.append(f"- {hn}: " + ", ".join(f"{s['object']} {s['n_kept']}/{s['n_candidates']}"
                                            for s in sorted(st, key=lambda s: s["n_kept"])))
    lines.append("")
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

def _synth_config(a) -> synth_lib.SynthConfig:
    de = a.decay_every or max(1, a.n_iter // 100)
    return synth_lib.SynthConfig(n_iter=a.n_iter, decay_every=de)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mango_jax.graspdata", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("data", help="synthesise and judge the training grasp set (resumable)")
    d.add_argument("--hands", nargs="*", default=None, help="default: the seen hands")
    d.add_argument("--objects", nargs="*", default=None, help=f"default: all of {TRAIN_SPLIT}")
    d.add_argument("--out", default=str(GRASPS_DIR))
    d.add_argument("--n-candidates", type=int, default=DataConfig.n_candidates)
    d.add_argument("--n-iter", type=int, default=synth_lib.SynthConfig.n_iter)
    d.add_argument("--decay-every", type=int, default=None,
                   help="annealing steps per temperature decay (default: n_iter / 100, so the "
                        "final temperature does not depend on n_iter)")
    d.add_argument("--min-per-pair", type=int, default=DataConfig.min_per_pair)
    d.add_argument("--max-rounds", type=int, default=DataConfig.max_rounds)
    d.add_argument("--objects-per-call", type=int, default=DataConfig.objects_per_call)
    d.add_argument("--prefilter-dist", type=float, default=DataConfig.prefilter_dist)
    d.add_argument("--candidates", default=str(CANDIDATES_DIR), help="candidate files (resume state)")
    d.add_argument("--phase", default="all", choices=["all", "synth", "judge"],
                   help="synth: candidates only; judge: simulate and finalise existing candidates")
    d.add_argument("--backend", default="auto", choices=["auto", "mjx", "c"])
    d.add_argument("--nthread", type=int, default=None, help="MuJoCo C threads (default: all cores)")
    d.add_argument("--max-minutes", type=float, default=None,
                   help="start no new accelerator call after this long (the next run resumes)")
    pr = sub.add_parser("priors", help="contact priors of the seen hands from their grasps")
    pr.add_argument("--hands", nargs="*", default=None)
    b = sub.add_parser("baseline", help="the synthesiser on the test splits (resumable)")
    b.add_argument("--hands", nargs="*", default=None)
    b.add_argument("--splits", nargs="*", default=list(TEST_SPLITS))
    b.add_argument("--n-iter", type=int, default=synth_lib.SynthConfig.n_iter)
    b.add_argument("--decay-every", type=int, default=None,
                   help="annealing steps per temperature decay (default: n_iter / 100, so the "
                        "final temperature does not depend on n_iter)")
    b.add_argument("--n-per-object", type=int, default=BaselineConfig.n_per_object)
    b.add_argument("--objects-limit", type=int, default=None, help="first N objects per split")
    b.add_argument("--objects-per-call", type=int, default=DataConfig.objects_per_call)
    b.add_argument("--candidates", default=str(CANDIDATES_DIR / "baseline"))
    b.add_argument("--cache", default=str(BASELINE_CACHE))
    b.add_argument("--phase", default="all", choices=["all", "synth", "judge"])
    b.add_argument("--backend", default="auto", choices=["auto", "mjx", "c"])
    b.add_argument("--nthread", type=int, default=None)
    b.add_argument("--max-minutes", type=float, default=None)
    sub.add_parser("report", help=f"write {REPORT.relative_to(REPO_ROOT)}")
    a = p.parse_args(argv)
    try:
        if a.cmd == "data":
            sc = _synth_config(a)
            cfg = DataConfig(n_candidates=a.n_candidates, min_per_pair=a.min_per_pair,
                             max_rounds=a.max_rounds, objects_per_call=a.objects_per_call,
                             prefilter_dist=a.prefilter_dist, synth=sc)
            print("config:", json.dumps(dataclasses.asdict(cfg)), flush=True)
            make_data(a.hands, a.objects, cfg, Path(a.out), a.backend, a.max_minutes,
                      Path(a.candidates), a.phase, a.nthread)
            if Path(a.out).resolve() == GRASPS_DIR.resolve():
                write_report(grasps_dir=Path(a.out))
        elif a.cmd == "priors":
            make_priors(a.hands)
        elif a.cmd == "baseline":
            cfg = BaselineConfig(n_per_object=a.n_per_object, synth=_synth_config(a))
            print("config:", json.dumps(dataclasses.asdict(cfg)), flush=True)
            run_baseline(a.hands, tuple(a.splits), cfg, a.backend, a.max_minutes, Path(a.cache),
                         a.objects_limit, Path(a.candidates), a.objects_per_call, a.nthread, a.phase)
            if Path(a.cache).resolve() == BASELINE_CACHE.resolve():
                write_report()
        else:
            print(write_report())
    except (ValueError, KeyError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
