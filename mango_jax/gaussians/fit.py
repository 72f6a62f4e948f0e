"""The four stages of geometry-oriented Gaussian construction (paper Sec. III-C).

  1. ``densify_stage`` (jit): normal-RGB supervision, depth-gradient-weighted L1 + D-SSIM, 3DGS
     clone/split from accumulated image-space gradients, opacity pruning, opacity sparsity after a
     warm-up. Fixed capacity N with an ``active`` mask, one ``lax.scan``.
  2. ``select_budget`` (host): top-G by o * A * (1 + beta * H), skipping redundant overlaps.
  3. ``refine_stage`` (jit): L_photo + L_surf + L_norm + L_plate on mu, R, sigma of the G survivors.
  4. ``assign_normals`` (host): sign of the shortest axis from the nearest mesh face.

``fit_mesh`` runs all four for one mesh; ``fit_meshes`` runs stages 1 and 3 vmapped over a batch of
objects (same config, so same shapes). Stages 1 and 3 are pure functions of (Scene, key), so callers
can jit/vmap them themselves.
"""
from __future__ import annotations

import time
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from mango_jax.gaussians import losses, raster, raycast
from mango_jax.gaussians.config import FitConfig
from mango_jax.gaussians.mesh import (MeshInput, bounding_sphere, closest_faces, normalise_curvature,
                                      surface_samples, vertex_mean_curvature)
from mango_jax.rotations import PRECISION


class Scene(NamedTuple):
    """Per-object arrays the jitted stages need (float32; stack along a leading axis to batch).

    cams: raycast.Cameras of C views; rgb [C, H, W, 3] normal-RGB targets; weight [C, H, W] depth-gradient
    weight W; samples [M, 3], sample_normals [M, 3] area-uniform mesh samples (m, outward unit);
    centre [3], radius [] bounding sphere (m).
    """
    cams: raycast.Cameras
    rgb: jax.Array
    weight: jax.Array
    samples: jax.Array
    sample_normals: jax.Array
    centre: jax.Array
    radius: jax.Array


class Primitives(NamedTuple):
    """G fitted primitives (NumPy, float32, object frame, metres).

    means [G, 3]; quats [G, 4] wxyz with R[:, 0] = normal axis (s1, thinnest) and R[:, 1:] in-plane;
    scales [G, 3] std devs sorted ascending (s1 <= s2 <= s3); normals [G, 3] outward unit;
    opacity [G] in (0, 1).
    """
    means: np.ndarray
    quats: np.ndarray
    scales: np.ndarray
    normals: np.ndarray
    opacity: np.ndarray


def prepare_scene(mesh_in: MeshInput, cfg: FitConfig) -> Scene:
    """Ray-cast targets and surface samples for one mesh (host)."""
    mesh = mesh_in.mesh
    rc = cfg.render
    centre, radius = bounding_sphere(mesh)
    cams = raycast.orbit_cameras(centre, radius, rc.n_views, rc.size, rc.fov_deg)
    tg = raycast.render_targets(mesh, cams, rc.size)
    weight = raycast.depth_weight(tg.depth, tg.mask)
    pts, nrm = surface_samples(mesh, cfg.refine.n_samples, seed=cfg.seed)
    return Scene(raycast.Cameras(*(jnp.asarray(x) for x in cams)), jnp.asarray(tg.rgb), jnp.asarray(weight),
                 jnp.asarray(pts), jnp.asarray(nrm), jnp.asarray(centre), jnp.asarray(radius, jnp.float32))


# ----------------------------------------------------------------------------------------------
# Parameters. Means are stored in units of the bounding radius around its centre, so that one
# learning rate fits objects of any size (and a batch of objects shares one optimiser).

def _logit(p):
    p = jnp.clip(p, 1e-4, 1 - 1e-4)
    return jnp.log(p) - jnp.log1p(-p)


def _activate(params, scene: Scene):
    means = scene.centre + scene.radius * params["means"]
    return (means, params["quats"], jnp.exp(params["log_scales"]),
            jax.nn.sigmoid(params["opacity"]), jax.nn.sigmoid(params["color"]))


def normal_to_quat(n: jax.Array) -> jax.Array:
    """Unit quaternions [P, 4] (wxyz) whose rotation takes the x axis to +-n [P, 3] (sign free: a
    Gaussian's axis has none; choosing n_x >= 0 keeps the half-angle formula away from its pole)."""
    n = n * jnp.where(n[:, :1] < 0, -1.0, 1.0)
    q = jnp.stack([1.0 + n[:, 0], jnp.zeros_like(n[:, 0]), -n[:, 2], n[:, 1]], -1)
    return q / jnp.linalg.norm(q, axis=-1, keepdims=True)


def init_params(scene: Scene, cfg: FitConfig) -> tuple[dict, jax.Array]:
    """Initial Gaussians at the first ``init_points`` surface samples, padded to capacity.

    Scales: mean distance to the 3 nearest other samples (3DGS init); colour: the sample's
    normal-RGB; identity rotation. Returns (params with leading dim N = capacity, active [N] bool).
    """
    dc = cfg.densify
    n0, cap = dc.init_points, dc.capacity
    if n0 > cap or n0 > scene.samples.shape[0]:
        raise ValueError(f"densify.init_points={n0} must be <= densify.capacity={cap} and <= refine.n_samples")
    p = scene.samples[:n0]
    d2 = jnp.sum((p[:, None] - p[None]) ** 2, -1) + jnp.eye(n0) * 1e9
    nn = -jax.lax.top_k(-d2, 3)[0]
    s = jnp.sqrt(jnp.maximum(jnp.mean(nn, -1), 1e-10))
    pad = cap - n0
    # Tangent discs: axis 0 along the sample normal, thinned by init_flat (1 = isotropic 3DGS init).
    log_s = jnp.log(s[:, None] * jnp.array([dc.init_flat, 1.0, 1.0]))
    quats = jnp.pad(normal_to_quat(scene.sample_normals[:n0]), ((0, pad), (0, 0)))
    quats = quats.at[n0:, 0].set(1.0)
    params = {
        "means": jnp.pad((p - scene.centre) / scene.radius, ((0, pad), (0, 0))),
        "quats": quats,
        "log_scales": jnp.pad(log_s, ((0, pad), (0, 0)), constant_values=-7.0),
        "opacity": jnp.full((cap,), _logit(dc.init_opacity)),
        "color": jnp.pad(_logit(0.5 * (scene.sample_normals[:n0] + 1.0)), ((0, pad), (0, 0))),
    }
    return params, jnp.arange(cap) < n0


def _densify_optimizer(cfg: FitConfig):
    dc = cfg.densify
    lrs = {"means": dc.lr_means, "quats": dc.lr_quats, "log_scales": dc.lr_scales,
           "opacity": dc.lr_opacity, "color": dc.lr_color}
    return optax.multi_transform({k: optax.adam(v, eps=1e-15) for k, v in lrs.items()},
                                 {k: k for k in lrs})


def _render_view(params, active, scene: Scene, view, offset, cfg: FitConfig):
    means, quats, scales, opacity, color = _activate(params, scene)
    rc = cfg.render
    cams = scene.cams
    out = raster.render(means, quats, scales, opacity, color, active, cams.rot[view], cams.trans[view],
                        cams.focal[view], cams.centre[view], height=rc.size, width=rc.size,
                        tile=rc.tile, k=rc.tile_k, offset2d=offset)
    lc = cfg.loss
    loss = losses.photo_loss(out.rgb, scene.rgb[view], scene.weight[view], lc.lambda_c, lc.lambda_s,
                             lc.ssim_window)
    return loss, out.visible


class DensifyState(NamedTuple):
    params: dict
    opt_state: optax.OptState
    active: jax.Array     # [N] bool
    grad_acc: jax.Array   # [N] summed image-space gradient norms (NDC)
    grad_cnt: jax.Array   # [N] views in which the Gaussian was visible


def _reset_rows(tree, rows, n):
    """Zero the optimiser moments of ``rows`` [N] bool (new or split Gaussians start fresh, as in 3DGS)."""
    def f(x):
        if x.ndim >= 1 and x.shape[0] == n:
            return jnp.where(rows.reshape((n,) + (1,) * (x.ndim - 1)), 0.0, x)
        return x
    return jax.tree.map(f, tree)


def _densify_and_prune(st: DensifyState, key, scene: Scene, cfg: FitConfig) -> DensifyState:
    """3DGS adaptive density control on fixed-capacity arrays.

    Candidates: active with mean gradient >= threshold, ranked by gradient; the r-th candidate takes
    the r-th free slot (candidates beyond the free capacity wait for the next round). Small ones are
    cloned (child = copy), large ones split (parent and child drawn from the parent's Gaussian,
    scales / 1.6). Then prune opacity < prune_opacity and scale > prune_scale * radius.
    """
    dc = cfg.densify
    p, active = st.params, st.active
    n = active.shape[0]
    avg = st.grad_acc / jnp.maximum(st.grad_cnt, 1.0)
    scales = jnp.exp(p["log_scales"])
    max_s = jnp.max(scales, -1)
    cand = active & (avg >= dc.grad_threshold)
    split = max_s > dc.percent_dense * scene.radius
    order = jnp.argsort(jnp.where(cand, -avg, jnp.inf))
    rank = jnp.zeros(n, jnp.int32).at[order].set(jnp.arange(n, dtype=jnp.int32))
    n_free = n - jnp.sum(active)
    free = jnp.argsort(active)  # inactive slots first (stable)
    take = cand & (rank < n_free)
    target = jnp.where(take, free[jnp.clip(rank, 0, n - 1)], n)  # n = out of range -> dropped

    rot = raster.quat_to_rotmat(p["quats"])
    k1, k2 = jax.random.split(key)
    z1 = jax.random.normal(k1, (n, 3))
    z2 = jax.random.normal(k2, (n, 3))
    off1 = jnp.einsum("nij,nj->ni", rot, scales * z1, precision=PRECISION) / scene.radius
    off2 = jnp.einsum("nij,nj->ni", rot, scales * z2, precision=PRECISION) / scene.radius
    is_split = take & split
    shrink = jnp.where(is_split[:, None], jnp.log(1.6), 0.0)
    child = dict(p)
    child["means"] = p["means"] + jnp.where(is_split[:, None], off2, 0.0)
    child["log_scales"] = p["log_scales"] - shrink
    parent = dict(p)
    parent["means"] = p["means"] + jnp.where(is_split[:, None], off1, 0.0)
    parent["log_scales"] = p["log_scales"] - shrink
    new = jax.tree.map(lambda a, c: a.at[target].set(c, mode="drop"), parent, child)
    new_slot = jnp.zeros(n, bool).at[target].set(True, mode="drop")
    active = active | new_slot
    opt_state = _reset_rows(st.opt_state, new_slot | is_split, n)

    opacity = jax.nn.sigmoid(new["opacity"])
    big = jnp.max(jnp.exp(new["log_scales"]), -1) > dc.prune_scale * scene.radius
    active = active & (opacity > dc.prune_opacity) & ~big
    zeros = jnp.zeros(n)
    return DensifyState(new, opt_state, active, zeros, zeros)


def densify_stage(scene: Scene, key: jax.Array, cfg: FitConfig) -> tuple[dict, jax.Array, jax.Array]:
    """Stage 1 for one object. Returns (params [N...], active [N] bool, loss history [iters]).

    Pure and jittable with ``cfg`` static; vmap over (scene, key) batches objects.
    """
    dc, rc = cfg.densify, cfg.render
    params, active = init_params(scene, cfg)
    opt = _densify_optimizer(cfg)
    n = active.shape[0]
    st = DensifyState(params, opt.init(params), active, jnp.zeros(n), jnp.zeros(n))
    n_views = scene.rgb.shape[0]
    ndc = 0.5 * rc.size  # d/d(pixel) -> d/d(NDC), the unit of the 3DGS threshold

    def loss_fn(params, offsets, active, views, opa_on):
        per_view, vis = jax.vmap(lambda v, o: _render_view(params, active, scene, v, o, cfg))(views, offsets)
        opacity = jax.nn.sigmoid(params["opacity"])
        l_opa = jnp.sum(opacity * active) / jnp.maximum(jnp.sum(active), 1.0)
        loss = jnp.mean(per_view) + opa_on * dc.lambda_opa * l_opa
        return loss, vis

    grad_fn = jax.value_and_grad(loss_fn, argnums=(0, 1), has_aux=True)

    def step(carry, i):
        st, key = carry
        key, k_view, k_dens = jax.random.split(key, 3)
        views = jax.random.choice(k_view, n_views, (rc.views_per_step,), replace=False)
        offsets = jnp.zeros((rc.views_per_step, n, 2))
        opa_on = (i >= dc.opa_warmup).astype(jnp.float32)
        (loss, vis), (g, g_off) = grad_fn(st.params, offsets, st.active, views, opa_on)
        updates, opt_state = opt.update(g, st.opt_state, st.params)
        params = optax.apply_updates(st.params, updates)
        # Per-view gradient norms; x views_per_step undoes the mean over views.
        gnorm = jnp.linalg.norm(g_off, axis=-1) * ndc * rc.views_per_step
        grad_acc = st.grad_acc + jnp.sum(gnorm * vis, 0)
        grad_cnt = st.grad_cnt + jnp.sum(vis, 0)
        st = DensifyState(params, opt_state, st.active, grad_acc, grad_cnt)
        do = (i >= dc.densify_from) & (i <= dc.densify_until) & (i % dc.densify_every == 0)
        st = jax.lax.cond(do, lambda s: _densify_and_prune(s, k_dens, scene, cfg), lambda s: s, st)
        return (st, key), loss

    (st, _), hist = jax.lax.scan(step, (st, key), jnp.arange(1, dc.iters + 1))
    # Final prune (opacity) so stage 2 sees only live Gaussians.
    active = st.active & (jax.nn.sigmoid(st.params["opacity"]) > dc.prune_opacity)
    return st.params, active, hist


# ----------------------------------------------------------------------------------------------

def max_projected_area(scales: np.ndarray) -> np.ndarray:
    """A_j = pi * s2 * s3: area of the 1-sigma ellipse seen face-on (the largest projection). [G]."""
    s = np.sort(scales, axis=-1)
    return np.pi * s[:, 1] * s[:, 2]


def select_budget(params: dict, active: np.ndarray, scene: Scene, vertices: np.ndarray,
                  vertex_curv: np.ndarray, cfg: FitConfig, seed: int = 0) -> dict:
    """Stage 2 (host): keep the top-G active Gaussians by o * A * (1 + beta * H); with
    ``select.suppress`` > 0, candidates within that many sigma of a kept one wait (``_suppress_redundant``).

    vertices [V, 3], vertex_curv [V] normalised mean curvature in [0, 1]. If fewer than G are active,
    the remainder is filled with fresh Gaussians at random surface samples (tau_f in-plane scale).
    Returns params (means, quats, log_scales, opacity, color) with leading dim G.
    """
    sc = cfg.select
    g = sc.budget
    p = {k: np.asarray(v) for k, v in params.items()}
    radius, centre = float(scene.radius), np.asarray(scene.centre)
    means = centre + radius * p["means"]
    idx = np.flatnonzero(np.asarray(active))
    _, nearest = cKDTree(vertices).query(means[idx])
    h = vertex_curv[nearest]
    score = (1.0 / (1.0 + np.exp(-p["opacity"][idx]))) * max_projected_area(np.exp(p["log_scales"][idx])) \
        * (1.0 + sc.beta * h)
    order = idx[np.argsort(-score, kind="stable")]
    keep = order[:g] if sc.suppress <= 0 else _suppress_redundant(
        means[order], np.exp(p["log_scales"][order]), p["quats"][order], g, sc.suppress, order)
    out = {k: v[keep] for k, v in p.items()}
    short = g - len(keep)
    if short > 0:
        rng = np.random.default_rng(seed)
        pick = rng.choice(scene.samples.shape[0], short, replace=False)
        pts, nrm = np.asarray(scene.samples)[pick], np.asarray(scene.sample_normals)[pick]
        fill = {"means": (pts - centre) / radius, "quats": np.tile([1.0, 0, 0, 0], (short, 1)),
                "log_scales": np.full((short, 3), np.log(cfg.refine.tau_f)),
                "opacity": np.zeros(short), "color": np.log(0.5 * (nrm + 1) + 1e-4) - np.log1p(-0.5 * (nrm + 1) + 1e-4)}
        out = {k: np.concatenate([out[k], fill[k]]).astype(np.float32) for k in out}
    return {k: jnp.asarray(v, jnp.float32) for k, v in out.items()}


def _suppress_redundant(means, scales, quats, g: int, k: float, ids):
    """Greedy top-G in score order that skips a candidate whose centre lies within k sigma of an
    already kept primitive (it adds little coverage). Skipped ones refill the budget in further passes
    at k/2, k/4, then without the test, each in score order, so the refill stays spread out too.
    means [N, 3], scales [N, 3], quats [N, 4] sorted by descending score; ids [N]. Returns [<=G]."""
    rot = np.asarray(raster.quat_to_rotmat(jnp.asarray(quats)))
    inv = np.einsum("nij,nj,nkj->nik", rot, 1.0 / np.maximum(scales, 1e-9) ** 2, rot)  # Sigma^-1
    kept, rest = [], list(range(len(means)))
    for kk in (k, k / 2, k / 4, 0.0):
        skipped = []
        for i in rest:
            if len(kept) == g:
                break
            if kept and kk > 0:
                d = means[i] - means[kept]
                if np.any(np.einsum("gi,gij,gj->g", d, inv[kept], d) < kk * kk):
                    skipped.append(i)
                    continue
            kept.append(i)
        rest = skipped
    return ids[np.asarray(kept, int)]


def _nearest_samples(means, samples, normals):
    """Nearest of M mesh samples for each of G points (brute force; G*M distances): (x [G,3], n [G,3])."""
    d2 = (jnp.sum(means ** 2, -1)[:, None] - 2 * means @ samples.T + jnp.sum(samples ** 2, -1)[None])
    j = jnp.argmin(d2, -1)
    return samples[j], normals[j]


def refine_stage(scene: Scene, params: dict, key: jax.Array, cfg: FitConfig) -> tuple[dict, jax.Array]:
    """Stage 3 for one object: optimise mu, R, sigma of G primitives (opacity, colour frozen) under
    L_photo + lambda_s L_surf + lambda_n L_norm + lambda_p L_plate. Returns (params, loss history)."""
    rf, rc = cfg.refine, cfg.render
    geo = ("means", "quats", "log_scales")
    frozen = {k: v for k, v in params.items() if k not in geo}
    train = {k: params[k] for k in geo}
    lrs = {"means": rf.lr_means, "quats": rf.lr_quats, "log_scales": rf.lr_scales}
    opt = optax.multi_transform({k: optax.adam(v, eps=1e-15) for k, v in lrs.items()}, {k: k for k in lrs})
    g = params["means"].shape[0]
    active = jnp.ones(g, bool)
    n_views = scene.rgb.shape[0]

    def loss_fn(train, views):
        full = {**train, **frozen}
        photo = jnp.mean(jax.vmap(lambda v: _render_view(full, active, scene, v, None, cfg)[0])(views))
        means = scene.centre + scene.radius * train["means"]
        x, nm = _nearest_samples(jax.lax.stop_gradient(means), scene.samples, scene.sample_normals)
        s_sorted, r_sorted = losses.sorted_axes(train["quats"], jnp.exp(train["log_scales"]))
        l_surf = losses.surface_loss(means, x)
        l_norm = losses.normal_loss(r_sorted[:, :, 0], nm)
        l_plate = losses.plate_loss(s_sorted, rf.tau_l, rf.tau_h, rf.tau_f)
        return photo + rf.lambda_surf * l_surf + rf.lambda_norm * l_norm + rf.lambda_plate * l_plate

    def step(carry, _):
        train, opt_state, key = carry
        key, k_view = jax.random.split(key)
        views = jax.random.choice(k_view, n_views, (rc.views_per_step,), replace=False)
        loss, grads = jax.value_and_grad(loss_fn)(train, views)
        updates, opt_state = opt.update(grads, opt_state, train)
        return (optax.apply_updates(train, updates), opt_state, key), loss

    (train, _, _), hist = jax.lax.scan(step, (train, opt.init(train), key), None, length=rf.iters)
    return {**train, **frozen}, hist


def assign_normals(mesh, means: np.ndarray, quats: np.ndarray, scales: np.ndarray):
    """Stage 4 (host): canonical frames with outward normals.

    Axes are sorted by scale (ascending); the shortest axis n^s takes the sign of the closest mesh
    face's normal n^m (n = sgn(n^s . n^m) n^s); R[:, 0] = n, and R[:, 2] is flipped if needed so that
    det R = +1. Returns (quats [G, 4] wxyz, scales [G, 3] sorted, normals [G, 3]).
    """
    order = np.argsort(scales, axis=-1)
    s = np.take_along_axis(scales, order, -1)
    r = np.asarray(raster.quat_to_rotmat(jnp.asarray(quats)))
    r = np.take_along_axis(r, order[:, None, :], -1)
    _, _, face = closest_faces(mesh, means)
    nm = np.asarray(mesh.face_normals)[face]
    sign = np.where(np.sum(r[:, :, 0] * nm, -1) < 0, -1.0, 1.0)
    r[:, :, 0] *= sign[:, None]
    det = np.linalg.det(r)
    r[:, :, 2] *= np.where(det < 0, -1.0, 1.0)[:, None]
    xyzw = Rotation.from_matrix(r).as_quat()
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], -1)
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    return q.astype(np.float32), s.astype(np.float32), r[:, :, 0].astype(np.float32)


# ----------------------------------------------------------------------------------------------

@partial(jax.jit, static_argnums=2)
def _densify_batch(scenes: Scene, keys: jax.Array, cfg: FitConfig):
    return jax.vmap(densify_stage, in_axes=(0, 0, None))(scenes, keys, cfg)


@partial(jax.jit, static_argnums=3)
def _refine_batch(scenes: Scene, params: dict, keys: jax.Array, cfg: FitConfig):
    return jax.vmap(refine_stage, in_axes=(0, 0, 0, None))(scenes, params, keys, cfg)


def _stack(trees):
    return jax.tree.map(lambda *xs: jnp.stack(xs), *trees)


def fit_meshes(mesh_inputs: list[MeshInput], cfg: FitConfig, key: jax.Array | None = None,
               timings: dict | None = None) -> list[Primitives]:
    """All four stages for a batch of meshes; stages 1 and 3 run as one vmapped jit call each.

    key: PRNG key (default: PRNGKey(cfg.seed)); each object gets fold_in(key, position in batch).
    timings: optional dict that receives per-stage wall seconds for the batch.
    """
    key = jax.random.PRNGKey(cfg.seed) if key is None else key
    t = time.perf_counter()
    scenes = [prepare_scene(m, cfg) for m in mesh_inputs]
    curv = [normalise_curvature(vertex_mean_curvature(m.mesh)) for m in mesh_inputs]
    t_prep = time.perf_counter() - t
    batch = _stack(scenes)
    k_dens, k_ref = jax.random.split(key)
    b = len(mesh_inputs)
    keys_d = jnp.stack([jax.random.fold_in(k_dens, i) for i in range(b)])
    keys_r = jnp.stack([jax.random.fold_in(k_ref, i) for i in range(b)])
    t = time.perf_counter()
    params, active, _ = jax.block_until_ready(_densify_batch(batch, keys_d, cfg))
    t_dens = time.perf_counter() - t
    t = time.perf_counter()
    sel = [select_budget(jax.tree.map(lambda x: x[i], params), np.asarray(active[i]), scenes[i],
                         np.asarray(m.mesh.vertices), curv[i], cfg, seed=cfg.seed)
           for i, m in enumerate(mesh_inputs)]
    t_sel = time.perf_counter() - t
    t = time.perf_counter()
    refined, _ = jax.block_until_ready(_refine_batch(batch, _stack(sel), keys_r, cfg))
    t_ref = time.perf_counter() - t
    t = time.perf_counter()
    out = [_finish(m, scenes[i], {k: v[i] for k, v in refined.items()}) for i, m in enumerate(mesh_inputs)]
    t_norm = time.perf_counter() - t
    if timings is not None:
        timings.update(prepare=t_prep, densify=t_dens, select=t_sel, refine=t_ref, normals=t_norm,
                       n_active=[int(a) for a in np.asarray(active).sum(-1)])
    return out


def _finish(mesh_input: MeshInput, scene: Scene, refined: dict) -> Primitives:
    """Stage 4 on one object's refined params (normalised frame) -> Primitives in metres."""
    p = {k: np.asarray(v) for k, v in refined.items()}
    means = (np.asarray(scene.centre) + float(scene.radius) * p["means"]).astype(np.float32)
    q, s, nrm = assign_normals(mesh_input.mesh, means, p["quats"], np.exp(p["log_scales"]))
    return Primitives(means, q, s, nrm, (1.0 / (1.0 + np.exp(-p["opacity"]))).astype(np.float32))


def fit_budgets(mesh_inputs: list[MeshInput], cfg: FitConfig, budgets: tuple[int, ...],
                key: jax.Array | None = None, timings: dict | None = None) -> dict[int, list[Primitives]]:
    """Primitives at several budgets G from one densification per object: {G: [Primitives [G]]}.

    Stage 1 does not depend on G, so it runs once (vmapped over the batch); stages 2-4 run per G
    with ``cfg.select.budget = G``. Each object gets the keys it would get fitted alone
    (``fit_mesh``), so a budget's result is that of ``fit_mesh`` with that budget (up to the
    float differences of batching). Fewer than G active Gaussians are topped up by
    ``select_budget``; ``timings["n_active"]`` [B] says how many were active.
    """
    from mango_jax.gaussians.config import override
    key = jax.random.PRNGKey(cfg.seed) if key is None else key
    t = time.perf_counter()
    scenes = [prepare_scene(m, cfg) for m in mesh_inputs]
    curv = [normalise_curvature(vertex_mean_curvature(m.mesh)) for m in mesh_inputs]
    batch = _stack(scenes)
    k_dens, k_ref = jax.random.split(key)
    b = len(mesh_inputs)
    keys_d = jnp.stack([jax.random.fold_in(k_dens, 0)] * b)
    keys_r = jnp.stack([jax.random.fold_in(k_ref, 0)] * b)
    t_prep = time.perf_counter() - t
    t = time.perf_counter()
    params, active, _ = jax.block_until_ready(_densify_batch(batch, keys_d, cfg))
    t_dens = time.perf_counter() - t
    out, t_g = {}, {}
    for g in budgets:
        t = time.perf_counter()
        cg = override(cfg, {"select.budget": int(g)})
        sel = [select_budget(jax.tree.map(lambda x: x[i], params), np.asarray(active[i]), scenes[i],
                             np.asarray(m.mesh.vertices), curv[i], cg, seed=cg.seed)
               for i, m in enumerate(mesh_inputs)]
        refined, _ = jax.block_until_ready(_refine_batch(batch, _stack(sel), keys_r, cg))
        out[int(g)] = [_finish(m, scenes[i], {k: v[i] for k, v in refined.items()})
                       for i, m in enumerate(mesh_inputs)]
        t_g[int(g)] = time.perf_counter() - t
    if timings is not None:
        timings.update(prepare=t_prep, densify=t_dens, per_budget=t_g,
                       n_active=[int(a) for a in np.asarray(active).sum(-1)])
    return out


def fit_mesh(mesh_input: MeshInput, cfg: FitConfig, key: jax.Array | None = None,
             timings: dict | None = None) -> Primitives:
    """All four stages for one mesh (see ``fit_meshes``)."""
    return fit_meshes([mesh_input], cfg, key, timings)[0]
