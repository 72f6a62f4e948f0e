"""Contact priors of the seen hands (paper Sec. III-D), host side: how often each hand keypoint
is in near-contact with the object over the hand's training grasps.

:func:`make_priors` writes ``<priors>/<hand>/contact_prior.npy`` (``--priors hands_mjcf`` puts it
beside the converted hand, where :func:`mango_jax.hands.contact_prior` reads it) and a picture
``<figures>/contact_prior_<hand>.png``.
"""
from __future__ import annotations

import dataclasses
import io
import json
from pathlib import Path

import numpy as np

from mango_jax.assets.fileio import atomic_write
from mango_jax.dataset.candidates import object_geometry
from mango_jax.dataset.grasps import (DEFAULT_ROOT, GRASPS_DIR, check_training_inputs, load_grasps,
                                      seen_hands)
from mango_jax.optim import synth as synth_lib


@dataclasses.dataclass(frozen=True)
class PriorConfig:
    """Contact prior: a hand surface point is in near-contact when within ``near_dist`` m of the
    object surface; frequencies are normalised by their maximum; alpha floors the weights."""
    near_dist: float = 0.005
    n_surface_points: int = 8192
    alpha: float = 0.1
    seed: int = 0


def hand_surface_points(hand, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Area-uniform points on the hand's link meshes in body frames: (body [M], local [M,3])."""
    import trimesh
    from scipy.spatial.transform import Rotation
    from mango_jax.hands import urdf_dir
    from mango_jax.hands.urdf import link_surface, read_urdf
    urdf = urdf_dir(hand.path, hand.meta) / Path(hand.meta["urdf"]).name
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
    from mango_jax.hands import kinematics
    check_training_inputs([hand.name], [])
    g = load_grasps(hand.name, grasps_dir)
    if len(g["q"]) == 0:
        raise ValueError(f"hand {hand.name!r} has no stored grasps under {grasps_dir}; run "
                         "`python -m mango_jax data data` first")
    check_training_inputs([], sorted(set(g["object"])))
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
    from mango_jax.optim.synth import _keypoints_at, reference_poses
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
                grasps_dir: Path = GRASPS_DIR, out: Path = DEFAULT_ROOT / "priors",
                figures: Path = DEFAULT_ROOT / "figures") -> dict:
    """Contact priors of ``hand_names`` (default: the seen hands) from the grasp set in
    ``grasps_dir``: ``out/<hand>/contact_prior.npy`` and ``figures/contact_prior_<hand>.png``.
    Returns per-hand summary numbers."""
    from mango_jax import hands as hands_lib
    hand_names = list(hand_names or seen_hands())
    # every hand's grasps exist, before the first prior is computed
    missing = [hn for hn in hand_names if not any(
        not f.name.startswith(".") for f in (Path(grasps_dir) / hn).glob("*.npz"))]
    if missing:
        raise FileNotFoundError(f"no grasps of hand(s) {missing} under {grasps_dir}; run "
                                f"`python -m mango_jax data data --hands {' '.join(missing)}` "
                                "or pass --grasps")
    summary = {}
    for hn in hand_names:
        hand = hands_lib.load_hand(hn)
        p = contact_prior(hand, cfg, grasps_dir)
        buf = io.BytesIO()
        np.save(buf, p["c"])
        atomic_write(Path(out) / hand.name / "contact_prior.npy", buf.getvalue())
        plot_prior(hand, p["c"], Path(figures) / f"contact_prior_{hn}.png")
        summary[hn] = dict(n_grasps=p["n_grasps"], c_mean=float(p["c"].mean()),
                           frac_above_half=float((p["c"] > 0.5).mean()), w_max=float(p["w"].max()))
        print(hn, json.dumps(summary[hn]), flush=True)
    return summary
