"""Candidate grasps of the training set and the baseline: synthesised on the accelerator into one
file per (hand, object, round), judged by the simulation test on CPU threads (host side).

A candidate file holds ``q`` [B, Q], the synthesiser's contacts, energies and seeds; judging adds
the simulation results and the setting they were made under (:func:`sim_signature`), so labels
of another setting are stale and are judged again. Files are written atomically.
"""
from __future__ import annotations

import dataclasses
import io
import json
import time
import zlib
from pathlib import Path

import numpy as np

from mango_jax.assets.fileio import atomic_write
from mango_jax.optim import synth as synth_lib


def npz_bytes(**arrays) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def stable_seed(*parts) -> int:
    """A 31-bit seed from names and numbers (independent of the order pairs are run in)."""
    return zlib.crc32("|".join(map(str, parts)).encode()) & 0x7FFFFFFF


def object_geometry(name: str, cfg: synth_lib.SynthConfig):
    """(ObjectMesh, ObjectGeometry) of a benchmark object or mesh path."""
    from mango_jax import objects
    obj = objects.load_object(name)
    hulls = objects.convex_decomposition(obj)
    if cfg.object_surface == "hulls":
        pts = synth_lib.hull_surface_points(hulls, cfg.n_sdf_samples, seed=0)
    elif cfg.object_surface == "mesh":
        pts, _ = objects.surface_samples(obj, cfg.n_sdf_samples, seed=0)
    else:
        raise ValueError(f"SynthConfig.object_surface={cfg.object_surface!r}; valid: 'hulls', 'mesh'")
    return obj, synth_lib.object_geometry(pts, hulls, cfg)


def candidate_path(cand: Path, hand: str, obj: str, rnd: int) -> Path:
    return Path(cand) / hand / f"{obj}.r{rnd}.npz"


def sim_signature(cfg=None) -> str:
    """The simulation setting a judgement was made under (JSON of SimConfig without the
    batching fields, and the library's protocol version). Labels judged under another setting
    are stale and are judged again."""
    from mango_jax import sim
    d = dataclasses.asdict(cfg or sim.SimConfig())
    for k in ("chunk", "c_chunk"):
        d.pop(k)
    d["protocol_version"] = sim.PROTOCOL_VERSION
    return json.dumps(d, sort_keys=True)


def is_judged(z: dict, signature: str | None = None) -> bool:
    """A candidate file's labels exist and were made under the current (or given) setting."""
    return "success" in z and str(z.get("sim_config", "")) == (signature or sim_signature())


def load_npz(path: Path, keys: tuple[str, ...] = ()) -> dict:
    """A candidate / grasp file as a dict; a malformed one raises an error naming it (BadFileError)."""
    from mango_jax.assets.fileio import load_npz as load_checked
    return load_checked(path, keys, "grasp data file")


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
            atomic_write(paths[i], npz_bytes(**arrays))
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
    from mango_jax import sim
    z = load_npz(path)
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
    atomic_write(path, npz_bytes(**z))
    return z


class Judge:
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
        from mango_jax import sim
        return obj_name, judge_file(path, sim.make_scene(self.hand, obj_name), self.backend,
                                    self.prefilter, self.nthread)

    def results(self):
        for fut in self.futures:
            yield fut.result()
        self.futures = []
