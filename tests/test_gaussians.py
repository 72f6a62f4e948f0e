"""Tests of mango_jax.gaussians: rasteriser (gradients, tiled vs dense), fitting on a sphere and a
cube (generated shapes, as the issue allows), bad meshes, file formats, ablation variants."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

import jax
import jax.numpy as jnp

from mango_jax.gaussians import config, fit, io, raster, raycast, variants
from mango_jax.gaussians.mesh import MeshError, load_mesh

# Small enough for ~1 minute on 2 cores; sphere and cube share one compilation (same shapes).
TEST_CFG = config.tiny_config()


def _camera(size):
    cams = raycast.orbit_cameras(np.zeros(3), 0.1, 1, size)
    return tuple(jnp.asarray(x[0]) for x in cams)


def _random_gaussians(key, g, spread=0.05, scale=0.01):
    k1, k2, k3, k4, k5 = jax.random.split(key, 5)
    means = spread * jax.random.normal(k1, (g, 3))
    quats = jax.random.normal(k2, (g, 4))
    scales = scale * jnp.exp(0.3 * jax.random.normal(k3, (g, 3)))
    opacity = jax.random.uniform(k4, (g,), minval=0.2, maxval=0.7)
    color = jax.random.uniform(k5, (g, 3))
    return means, quats, scales, opacity, color


def test_raster_gradients_match_finite_differences():
    from jax.test_util import check_grads
    prev = jax.config.jax_enable_x64
    jax.config.update("jax_enable_x64", True)
    try:
        size = 8
        rot, trans, focal, centre = (jnp.asarray(x, jnp.float64) for x in _camera(size))
        # Large, half-transparent Gaussians: every one overlaps every tile and alpha stays below the
        # 0.99 clip, so the image is smooth in all parameters and finite differences are valid.
        means, quats, scales, opacity, color = (jnp.asarray(x, jnp.float64) for x in
                                                _random_gaussians(jax.random.PRNGKey(0), 4, 0.02, 0.03))
        active = jnp.ones(4, bool)
        w = jax.random.normal(jax.random.PRNGKey(1), (size, size, 3), jnp.float64)

        def loss(means, quats, log_scales, opacity, color):
            out = raster.render(means, quats, jnp.exp(log_scales), opacity, color, active, rot, trans,
                                focal, centre, height=size, width=size, tile=4, k=4)
            return jnp.sum(out.rgb * w)

        check_grads(loss, (means, quats, jnp.log(scales), opacity, color), order=1, modes=("rev",),
                    atol=1e-6, rtol=1e-4, eps=1e-6)
    finally:
        jax.config.update("jax_enable_x64", prev)


def test_tiled_render_matches_dense_reference():
    size, g = 32, 48
    cam = _camera(size)
    params = _random_gaussians(jax.random.PRNGKey(2), g)
    active = jnp.arange(g) < 40  # some inactive slots must be ignored

    def image(fn, *p, **kw):
        return fn(*p, active, *cam, height=size, width=size, **kw).rgb

    tiled = jax.jit(lambda *p: image(raster.render, *p, tile=8, k=g))
    dense = jax.jit(lambda *p: image(raster.render_dense, *p))
    a, b = tiled(*params), dense(*params)
    assert float(jnp.max(a)) > 0.2  # something was drawn
    # The tiled path drops a Gaussian outside its 3-sigma box: at most o * exp(-4.5) < 0.008 per pixel.
    np.testing.assert_allclose(a, b, atol=8e-3)
    assert float(jnp.mean(jnp.abs(a - b))) < 1e-4
    # Same gradients (VJP with a random cotangent), as gsplat tests its fast path.
    ct = jax.random.normal(jax.random.PRNGKey(3), (size, size, 3))
    ga = jax.grad(lambda m: jnp.sum(tiled(m, *params[1:]) * ct))(params[0])
    gb = jax.grad(lambda m: jnp.sum(dense(m, *params[1:]) * ct))(params[0])
    np.testing.assert_allclose(ga, gb, atol=1e-2 * float(jnp.max(jnp.abs(gb))))
    # Inactive Gaussians do not change the image.
    moved = (params[0].at[45].add(0.01),) + params[1:]
    np.testing.assert_array_equal(tiled(*moved), a)


def test_targets_and_depth_weight():
    mesh = trimesh.creation.icosphere(3, radius=0.05)
    cams = raycast.orbit_cameras(np.zeros(3), 0.05 * np.sqrt(3), 3, 32)
    tg = raycast.render_targets(mesh, cams, 32)
    hit = tg.mask > 0
    assert 0.1 < hit.mean() < 0.9
    # Normal colour decodes to unit vectors facing the camera; depth is positive where hit.
    n = 2 * tg.rgb[hit] - 1
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-4)
    assert np.all(tg.depth[hit] > 0) and np.all(tg.rgb[~hit] == 0)
    w = raycast.depth_weight(tg.depth, tg.mask)
    assert np.all(w[~hit] == 1.0) and np.all((w >= 1.0) & (w <= 2.0))
    assert np.isclose(w.max(), 2.0)


@pytest.fixture(scope="module")
def sphere_fit():
    mesh = trimesh.creation.icosphere(4, radius=0.05)
    return mesh, fit.fit_mesh(load_mesh(mesh, "sphere"), TEST_CFG)


@pytest.fixture(scope="module")
def cube_fit():
    mesh = trimesh.creation.box((0.06, 0.06, 0.06))
    return mesh, fit.fit_mesh(load_mesh(mesh, "cube"), TEST_CFG)


def test_sphere_normals_radial_and_plates_thin(sphere_fit):
    _, p = sphere_fit
    assert p.means.shape == (256, 3) and p.quats.shape == (256, 4)
    radial = p.means / np.linalg.norm(p.means, axis=1, keepdims=True)
    ang = np.degrees(np.arccos(np.clip(np.sum(radial * p.normals, 1), -1, 1)))
    assert ang.max() < 5.0, f"worst normal {ang.max():.2f} deg from radial"
    off = np.abs(np.linalg.norm(p.means, axis=1) - 0.05)
    assert np.percentile(off, 95) < 1e-3 and off.max() < 5e-3  # 2% and 10% of the radius
    ratio = p.scales[:, 0] / p.scales[:, 2]
    assert np.median(ratio) < 0.3, f"median s1/s3 = {np.median(ratio):.2f}"
    assert np.all(np.diff(p.scales, axis=1) >= 0)  # sorted, axis 0 = normal
    # Frame convention: R[:, 0] is the normal.
    r = np.asarray(raster.quat_to_rotmat(jnp.asarray(p.quats)))
    np.testing.assert_allclose(r[:, :, 0], p.normals, atol=1e-5)


def _cube_coords(p):
    """Primitive centres in cube units: sorted |x| / half-side (last = on-face coordinate)."""
    return np.sort(np.abs(p.means / 0.03), 1)


def test_cube_primitives_on_faces_and_aligned(cube_fit):
    _, p = cube_fit
    x = _cube_coords(p)
    assert np.percentile(np.abs(x[:, 2] - 1.0) * 0.03, 95) < 1.5e-3  # on a face (m)
    face_axis = np.argmax(np.abs(p.means), 1)
    want = np.eye(3)[face_axis] * np.sign(p.means[np.arange(len(p.means)), face_axis])[:, None]
    ang = np.degrees(np.arccos(np.clip(np.sum(want * p.normals, 1), -1, 1)))
    assert np.percentile(ang, 95) < 5.0, f"95th percentile normal error {np.percentile(ang, 95):.1f} deg"


def test_cube_denser_along_edges(cube_fit):
    _, p = cube_fit
    x = _cube_coords(p)
    band = 0.2  # edge band: within 20% of the half-side from an edge
    share = np.mean(x[:, 1] > 1 - band)
    assert share > 1 - (1 - band) ** 2  # more than the band's share of the face area


def test_bad_meshes_raise_clear_errors():
    with pytest.raises(MeshError, match="no faces"):
        load_mesh(trimesh.Trimesh(vertices=np.random.rand(10, 3), faces=np.zeros((0, 3), int)), "empty")
    box = trimesh.creation.box()
    v = box.vertices.copy()
    v[0, 1] = np.nan
    with pytest.raises(MeshError, match="NaN"):
        load_mesh(trimesh.Trimesh(v, box.faces, process=False), "nan")
    with pytest.raises((FileNotFoundError, KeyError)):
        load_mesh("/nonexistent/thing.ply")


def test_ply_layout_round_trip(tmp_path, cube_fit):
    _, p = cube_fit
    path = tmp_path / "cube.ply"
    io.save_ply(path, p)
    raw = path.read_bytes()
    header = raw[:raw.index(b"end_header\n")].decode().splitlines()
    assert header[:3] == ["ply", "format binary_little_endian 1.0", "element vertex 256"]
    assert [h.split()[2] for h in header[3:]] == list(io.PLY_FIELDS)
    assert all(h.startswith("property float ") for h in header[3:])
    assert len(raw) == raw.index(b"end_header\n") + 11 + 256 * 17 * 4
    arr = io.read_ply(path)
    np.testing.assert_allclose(arr["opacity"], np.log(p.opacity / (1 - p.opacity)), rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(arr["scale_1"], np.log(p.scales[:, 1]), rtol=1e-6)
    np.testing.assert_allclose(0.5 + io.SH_C0 * arr["f_dc_2"], 0.5 * (p.normals[:, 2] + 1), atol=1e-6)
    back = io.from_ply_array(arr)
    for a, b in zip(back, p):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
    # npz round trip keeps the arrays and metadata.
    io.save_npz(tmp_path / "cube.npz", p, name="cube", meta={"k": 1})
    q, info = io.load_npz(tmp_path / "cube.npz")
    assert info["name"] == "cube" and info["meta"] == {"k": 1} and info["has_covariance"]
    for a, b in zip(q, p):
        np.testing.assert_array_equal(a, b)


def test_variants_on_a_benchmark_object():
    mesh = load_mesh("ycb+banana").mesh
    for fn in (variants.mesh_fitted, variants.point_cloud):
        p = fn(mesh, 256, seed=0, n_samples=6000)
        io.check_primitives(p, fn.__name__)
        assert p.means.shape == (256, 3)
        assert np.all(np.diff(p.scales, axis=1) >= -1e-9)
        _, dist = trimesh.proximity.closest_point(mesh, p.means)[:2]
        assert dist.max() < 1e-4  # both sample the surface itself
    pc = variants.point_cloud(mesh, 256, seed=0, n_samples=6000)
    assert np.ptp(pc.scales) == 0.0  # no covariance: one nominal isotropic scale


def test_config_override_rejects_unknown_keys():
    cfg = config.override(config.default_config(), {"refine.tau_f": 0.004})
    assert cfg.refine.tau_f == 0.004 and config.default_config().refine.tau_f == 3e-3
    with pytest.raises(ValueError, match="tau_q"):
        config.override(cfg, {"refine.tau_q": 1.0})
    assert config.default_config().select.budget == 256 and config.default_config().select.beta == 0.2
    assert config.default_config().densify.lambda_opa == 0.02


def test_full_resolution_config_traces():
    """The GPU defaults are consistent (shapes, tiles, capacity): trace both stages without running."""
    cfg = config.default_config()
    c, s, m = cfg.render.n_views, cfg.render.size, cfg.refine.n_samples
    f32 = jnp.float32
    spec = jax.ShapeDtypeStruct
    scene = fit.Scene(raycast.Cameras(spec((c, 3, 3), f32), spec((c, 3), f32), spec((c,), f32), spec((c, 2), f32)),
                      spec((c, s, s, 3), f32), spec((c, s, s), f32), spec((m, 3), f32), spec((m, 3), f32),
                      spec((3,), f32), spec((), f32))
    key = jax.random.PRNGKey(0)
    params, active, hist = jax.eval_shape(lambda sc, k: fit.densify_stage(sc, k, cfg), scene, key)
    assert active.shape == (cfg.densify.capacity,) and hist.shape == (cfg.densify.iters,)
    g = cfg.select.budget
    sel = {k: spec((g,) + v.shape[1:], f32) for k, v in params.items()}
    out, _ = jax.eval_shape(lambda sc, p, k: fit.refine_stage(sc, p, k, cfg), scene, sel, key)
    assert out["means"].shape == (g, 3)


def test_duplicate_faces_are_dropped():
    from mango_jax.gaussians.mesh import drop_duplicate_faces
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    doubled = trimesh.Trimesh(box.vertices, np.concatenate([box.faces, box.faces[:4, ::-1]]), process=False)
    out, n = drop_duplicate_faces(doubled)
    assert n == 4 and len(out.faces) == len(box.faces)
    np.testing.assert_array_equal(out.faces, box.faces)  # the original (first) copies are kept
    assert drop_duplicate_faces(box)[1] == 0


def test_cli_fit_resumes_and_refits_changed_meshes(tmp_path, cube_fit, capsys):
    """`fit` writes all files, skips done objects, and refits one whose mesh hash changed."""
    from mango_jax.gaussians import cli
    sets = [f"--config.{k}={v}" for k, v in config.TINY.items()]  # the same compiled shapes as TEST_CFG
    args = ["fit", "contactdb+cube_small", "--out", str(tmp_path), "--preset", "cpu", *sets]
    assert cli.main(args) == 0
    stem = "contactdb+cube_small"
    for f in (f"{stem}.npz", f"{stem}.ply", f"mesh_fitted/{stem}.npz", f"point_cloud/{stem}.npz"):
        assert (tmp_path / f).is_file(), f
    prim, info = io.load_npz(tmp_path / f"{stem}.npz")
    assert info["meta"]["mesh_sha256"] == load_mesh(stem).sha256
    capsys.readouterr()
    assert cli.main(args) == 0
    assert "1 already done, 0 to fit" in capsys.readouterr().out
    info["meta"]["mesh_sha256"] = "0" * 64       # as if the mesh had changed since the fit
    io.save_npz(tmp_path / f"{stem}.npz", prim, name=info["name"], kind=info["kind"], meta=info["meta"])
    assert cli.main(args) == 0
    assert "0 already done, 1 to fit (1 stale" in capsys.readouterr().out
    assert io.load_npz(tmp_path / f"{stem}.npz")[1]["meta"]["mesh_sha256"] == load_mesh(stem).sha256


def test_size_curvature_metric_sees_edges_of_a_box(cube_fit):
    """The ball curvature separates a box's edges from its faces; the nearest-vertex one hardly
    can (every vertex of this 8-vertex box is a corner)."""
    from mango_jax.gaussians import quality
    mesh, p = cube_fit
    edge_dist = (1 - _cube_coords(p)[:, 1]) * 0.03               # m from the nearest edge

    def with_size(size):                                          # in-plane size, thin plates
        s = np.stack([np.full_like(size, 1e-5), size + 1e-4, size + 1e-4], 1)
        return quality.metrics(p._replace(scales=s.astype(np.float32)), mesh)

    small_at_edges, big_at_edges = with_size(edge_dist), with_size(0.03 - edge_dist)
    assert small_at_edges["size_curv_spearman"] < -0.5, small_at_edges
    assert big_at_edges["size_curv_spearman"] > 0.5, big_at_edges
    assert not abs(small_at_edges["size_curv_spearman_vertex"]) > 0.3      # little or no signal
