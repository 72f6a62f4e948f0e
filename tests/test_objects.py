"""Object loading, repair, sampling, mass properties and convex decomposition on the real objects."""
import dataclasses

import numpy as np
import pytest
import trimesh

from mango_jax import assets, objects
from mango_jax.objects import decompose, mass

CFG = objects.DecompositionConfig()


@pytest.fixture(scope="module")
def all_loaded():
    return {n: objects.load_object(n) for n in assets.all_objects()}


def test_all_benchmark_objects_load(all_loaded):
    assert len(all_loaded) == 87
    for name, obj in all_loaded.items():
        assert obj.name == name
        m = obj.mesh
        assert len(m.faces) > 0 and np.isfinite(m.vertices).all()
        assert len(obj.sha256) == 64 and obj.sha256 == objects.mesh_sha256(m)
        assert isinstance(obj.repairs, tuple) and all(isinstance(r, str) for r in obj.repairs)
        assert m.is_watertight == ("not watertight (open cracks kept)" not in obj.repairs)
        # Repairs never move geometry: the bounding box is the published one.
        raw = trimesh.load(assets.object_path(name), force="mesh", process=False)
        np.testing.assert_allclose(m.bounds, raw.bounds, atol=1e-9)
        assert m.volume > 0  # normals outward overall


def test_load_is_deterministic():
    a, b = objects.load_object("ycb+mug"), objects.load_object("ycb+mug")
    assert a.sha256 == b.sha256 and a.repairs == b.repairs
    assert any("winding" in r for r in a.repairs)  # the mug has one flipped face upstream


def test_load_by_path_uses_stem(tmp_path):
    path = assets.object_path("contactdb+cube_small")
    obj = objects.load_object(path)
    assert obj.name == "cube_small"
    assert obj.sha256 == objects.load_object("contactdb+cube_small").sha256
    stl = tmp_path / "my_cube.stl"
    obj.mesh.export(stl)  # STL stores per-face vertices: loading must merge them again
    again = objects.load_object(stl)
    assert again.name == "my_cube" and again.mesh.is_watertight
    assert any("merged" in r for r in again.repairs)
    assert again.mesh.volume == pytest.approx(obj.mesh.volume, rel=1e-6)


def test_cube_mass_properties():
    obj = objects.load_object("contactdb+cube_small")
    lo, hi = obj.mesh.bounds
    side = hi - lo
    assert obj.mesh.is_watertight
    np.testing.assert_allclose(side, side.mean(), rtol=1e-3)  # it is a cube
    mp = objects.mass_properties(obj)
    assert mp.volume == pytest.approx(np.prod(side), rel=1e-3)
    assert mp.mass == pytest.approx(500.0 * np.prod(side), rel=1e-3)
    np.testing.assert_allclose(mp.com, (lo + hi) / 2, atol=1e-5)
    a = side.mean()
    np.testing.assert_allclose(mp.inertia, np.eye(3) * mp.mass * a * a / 6, rtol=1e-2,
                               atol=1e-3 * mp.mass * a * a)
    assert objects.mass_properties(obj, density=1000.0).mass == pytest.approx(2 * mp.mass)
    with pytest.raises(ValueError, match="density"):
        objects.mass_properties(obj, density=0.0)


def test_open_mesh_mass_from_decomposition():
    obj = objects.load_object("contactdb+binoculars")
    assert not obj.mesh.is_watertight
    mp = objects.mass_properties(obj)
    hull = obj.mesh.convex_hull
    assert 0.1 * hull.volume < mp.volume <= hull.volume * 1.05
    assert hull.contains(mp.com[None])[0]
    ev = np.linalg.eigvalsh(mp.inertia)
    assert (ev > 0).all() and ev[2] <= ev[0] + ev[1] + 1e-12  # a physical inertia tensor


def test_surface_samples_on_surface_with_outward_normals():
    for name in ["contactdb+cube_small", "contactdb+hammer", "contactdb+water_bottle"]:
        obj = objects.load_object(name)
        pts, nrm = objects.surface_samples(obj, 500, seed=1)
        assert pts.shape == (500, 3) and nrm.shape == (500, 3)
        assert pts.dtype == np.float32 and nrm.dtype == np.float32
        _, dist, _ = trimesh.proximity.closest_point(obj.mesh, pts)
        assert dist.max() < 1e-6
        np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-5)
        eps = 1e-3 * np.linalg.norm(obj.mesh.extents)
        outside = ~obj.mesh.contains(pts + eps * nrm)
        inside = obj.mesh.contains(pts - eps * nrm)
        assert outside.mean() > 0.95 and inside.mean() > 0.95, name
    p1, _ = objects.surface_samples(obj, 50, seed=3)
    p2, _ = objects.surface_samples(obj, 50, seed=3)
    p3, _ = objects.surface_samples(obj, 50, seed=4)
    assert np.array_equal(p1, p2) and not np.array_equal(p1, p3)


@pytest.mark.parametrize("label", ["default", "fine"])
def test_committed_decompositions_cover_benchmark_and_respect_bounds(all_loaded, label):
    """Both decompositions the simulation test uses (the nominal 8 hulls and the robust variant's
    16) are package data: judging never waits for CoACD on a fresh machine."""
    from mango_jax.sim.variants import FINE_DECOMPOSITION
    cfg = {"default": CFG, "fine": FINE_DECOMPOSITION}[label]
    committed, _ = objects.cache_dirs()
    errors = []
    for name, obj in all_loaded.items():
        path = committed / decompose._cache_name(obj, cfg)
        assert path.is_file(), (f"{name}: run `python -m mango_jax objects decompose --all "
                                f"--decompositions {label} --out {committed}`")
        hulls = objects.load_hulls(path)
        assert 1 <= len(hulls) <= cfg.max_hulls
        for h in hulls:
            assert 4 <= len(h.vertices) <= cfg.max_vertices_per_hull
            assert h.is_watertight and h.volume > 0
            assert h.is_convex
        if obj.mesh.is_watertight:  # only these have a trustworthy reference volume
            union = mass._union(hulls).volume
            errors.append(abs(union - obj.mesh.volume) / obj.mesh.volume)
    assert len(errors) >= 10
    assert np.median(errors) < 0.1 and max(errors) < 0.5


def test_fresh_decomposition_and_cache_hit(tmp_path, monkeypatch):
    monkeypatch.setenv("MANGO_CACHE", str(tmp_path))
    obj = objects.load_object("contactdb+hammer")
    cfg = dataclasses.replace(CFG, max_hulls=3, max_vertices_per_hull=16)
    hulls = objects.convex_decomposition(obj, cfg)  # not in the committed cache: runs CoACD
    files = list((tmp_path / "convex").glob("*.npz"))
    assert len(files) == 1 and cfg.key() in files[0].name and obj.sha256[:20] in files[0].name
    assert 1 <= len(hulls) <= 3 and all(len(h.vertices) <= 16 for h in hulls)
    assert abs(mass._union(hulls).volume - obj.mesh.volume) / obj.mesh.volume < 0.5

    def no_coacd(*a, **k):
        raise AssertionError("cache miss: CoACD ran again")

    monkeypatch.setattr(decompose, "_run_coacd", no_coacd)
    again = objects.convex_decomposition(obj, cfg)
    assert len(again) == len(hulls)
    for a, b in zip(hulls, again):
        np.testing.assert_allclose(a.vertices, b.vertices, atol=1e-6)
    # filling another folder (the committed cache) copies the user cache's file, bit for bit
    out = tmp_path / "commit"
    rec, = decompose.decompose_all(["contactdb+hammer"], out, cfg)
    assert not rec["cached"] and rec["hulls"] == len(hulls)
    assert (out / files[0].name).read_bytes() == files[0].read_bytes()


def test_bounded_hull_simplifies_to_vertex_bound():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(2000, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)  # all on a sphere: every point is a vertex
    hull = decompose.bounded_hull(pts, 24)
    assert len(hull.vertices) <= 24 and hull.is_convex
    assert hull.volume > 0.6 * (4 / 3 * np.pi)
    assert decompose.bounded_hull(np.c_[pts[:, :2], np.zeros(2000)], 24) is None  # flat


def _write(path, text):
    path.write_text(text)
    return path


def test_bad_inputs(tmp_path):
    with pytest.raises(KeyError, match="ycb\\+no_such_thing"):
        objects.load_object("ycb+no_such_thing")
    with pytest.raises(KeyError, match="neither a mesh file"):
        objects.load_object("banana")
    with pytest.raises(assets.AssetError, match="missing.ply"):
        objects.load_object(tmp_path / "missing.ply")
    nofaces = _write(tmp_path / "nofaces.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    with pytest.raises(ValueError, match="nofaces.obj.*no faces"):
        objects.load_object(nofaces)
    nan = _write(tmp_path / "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nv 0 0 1\n"
                 "f 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n")
    with pytest.raises(ValueError, match="nan.obj.*NaN"):
        objects.load_object(nan)
    flat = _write(tmp_path / "flat.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n")
    with pytest.raises(ValueError, match="flat.obj.*zero volume"):
        objects.load_object(flat)
    with pytest.raises(ValueError, match="n=0"):
        objects.surface_samples(objects.load_object("contactdb+cube_small"), 0)


def test_hole_filling_never_duplicates_a_face():
    # Lone triangles and pairs in a cracked mesh have 3- and 4-edge rims; "filling" them would add
    # the same faces reversed. ycb+banana has many such pieces.
    obj = objects.load_object("ycb+banana")
    f = np.sort(obj.mesh.faces, axis=1)
    assert len(np.unique(f, axis=0)) == len(f)
    assert any("filled" in r for r in obj.repairs)
