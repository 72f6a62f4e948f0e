"""Object collision fidelity (mango_jax.objects.shapes / primitives / fidelity): exact distances,
primitive substitution on made primitives and on benchmark objects, the opt-in scene, the CLI."""
import json

import numpy as np
import pytest
import trimesh

from mango_jax import objects, sim
from mango_jax.objects import fidelity as F
from mango_jax.objects import fidelity_report
from mango_jax.objects import shapes as S
from mango_jax.objects.mesh import mesh_sha256

RNG = np.random.default_rng(0)
FAST = F.FidelityConfig(n_surface=4000, n_volume=100000)
PRIM = objects.PrimitiveConfig(n_samples=4000)


def _obj(mesh: trimesh.Trimesh, name: str) -> objects.ObjectMesh:
    return objects.ObjectMesh(name=name, mesh=mesh, repairs=(), sha256=mesh_sha256(mesh))


def _random_rot():
    return trimesh.transformations.random_rotation_matrix(RNG.random(3))[:3, :3]


def test_triangle_distance_is_exact():
    m = trimesh.creation.icosphere(3, radius=0.05)
    m.vertices += RNG.normal(size=m.vertices.shape) * 0.002
    p = RNG.normal(size=(400, 3)) * 0.04
    brute = np.array([np.linalg.norm(trimesh.triangles.closest_point(m.triangles, np.repeat(x[None], len(m.faces), 0))
                                     - x, axis=1).min() for x in p])
    assert np.abs(S._dense_distance(p, m.triangles) - brute).max() < 1e-12
    assert np.abs(S.triangle_distance(p, m.triangles) - brute).max() < 1e-12   # pruned (>128)


@pytest.mark.parametrize("kind,size", [("sphere", [0.03]), ("capsule", [0.02, 0.04]),
                                       ("cylinder", [0.02, 0.04]), ("box", [0.02, 0.04, 0.01]),
                                       ("capsule", [4.5e-4, 6.8e-4])])   # sub-mm: still a volume
def test_primitive_signed_distance_matches_its_mesh(kind, size):
    p = S.CollisionPrimitive.make(kind, [0.01, -0.02, 0.03], _random_rot(), size)
    m = p.mesh()
    assert m.is_volume
    x = np.asarray(p.pos) + RNG.normal(size=(1500, 3)) * 2 * max(size)
    ref = S.triangle_distance(x, m.triangles) * np.where(m.contains(x), -1, 1)
    assert np.abs(p.signed_distance(x) - ref).max() < 2 * S.TESSELLATION_TOL
    assert p.volume == pytest.approx(m.volume, rel=5e-3 if size[0] > 0.01 else 0.05)
    assert (p.bounds()[0] <= m.bounds[0] + 1e-9).all() and (p.bounds()[1] >= m.bounds[1] - 1e-9).all()
    assert S.CollisionPrimitive.from_dict(json.loads(json.dumps(p.to_dict()))) == p


def test_union_depth_sees_overlaps():
    # two 4 cm cubes overlapping by 2 cm in x: near the middle the union (6 x 4 x 4 cm) is 2 cm
    # deep, deeper than either cube alone
    a, b = trimesh.creation.box([0.04] * 3), trimesh.creation.box([0.04] * 3)
    a.apply_translation([-0.01, 0, 0])
    b.apply_translation([0.01, 0, 0])
    x = np.array([[0.005, 0.0, 0.0], [0.0, 0.0, 0.03], [0.04, 0.0, 0.0]])
    per = S.shape_distances([a, b], x)
    assert per[:, 0] == pytest.approx([-0.005, -0.015])
    assert S.union_signed_distance([a, b], x) == pytest.approx([-0.02, 0.01, 0.01])


def _hull_vs_primitive(mesh, name, kind):
    obj = _obj(mesh, name)
    hull = objects.bounded_hull(mesh.vertices, 32)
    shapes, fits = objects.substitute(obj, [hull], PRIM)
    assert [s.type for s in shapes] == [kind] and fits[0]["type"] == kind
    samples = objects.surface_samples(obj, FAST.n_surface, seed=0)[0]
    return F.surface_distance(samples, [hull]), F.surface_distance(samples, shapes), shapes, hull


def test_sphere_primitive_exact_where_the_32_vertex_hull_is_not():
    mesh = trimesh.creation.icosphere(5, radius=0.04)
    hull_d, prim_d, (s,), hull = _hull_vs_primitive(mesh, "sphere", "sphere")
    assert hull_d["p95"] > 2.0 and hull_d["outside"]["frac"] > 0.99   # facets cut the sphere
    assert prim_d["p95"] < 0.05 and prim_d["max"] < 0.1
    assert s.size[0] == pytest.approx(0.04, abs=5e-5)
    v_hull = F.volume_difference(_obj(mesh, "sphere"), [hull], FAST.n_volume)
    v_prim = F.volume_difference(_obj(mesh, "sphere"), [s], FAST.n_volume)
    exact = 100 * (hull.volume / mesh.volume - 1)
    assert exact < -10 and abs(v_hull["diff_pct"] - exact) < 4 * v_hull["diff_pct_se"] + 0.2
    assert abs(v_prim["diff_pct"]) < 0.5 and v_prim["sym_diff_pct"] < 0.5


def test_capsule_and_cylinder_primitives():
    cap = trimesh.creation.capsule(height=0.06, radius=0.015, count=[48, 48])
    cap.apply_transform(trimesh.transformations.random_rotation_matrix(RNG.random(3)))
    hull_d, prim_d, (s,), _ = _hull_vs_primitive(cap, "capsule", "capsule")
    assert hull_d["p95"] > 1.0 and prim_d["p95"] < 0.1
    assert s.size[:2] == pytest.approx((0.015, 0.03), abs=2e-4)
    cyl = trimesh.creation.cylinder(radius=0.04, height=0.05, sections=128)
    hull_d, prim_d, (s,), _ = _hull_vs_primitive(cyl, "cylinder", "cylinder")
    assert hull_d["p95"] > 0.5 and prim_d["p95"] < 0.05


def test_box_primitive_and_nothing_fits_a_torus():
    box = trimesh.creation.box([0.06, 0.03, 0.02])
    box.apply_transform(trimesh.transformations.random_rotation_matrix(RNG.random(3)))
    hull_d, prim_d, (s,), _ = _hull_vs_primitive(box, "box", "box")
    assert hull_d["max"] < 1e-6 and prim_d["max"] < 1e-6
    assert sorted(2 * np.array(s.size)) == pytest.approx([0.02, 0.03, 0.06], abs=1e-7)
    torus = trimesh.creation.torus(0.04, 0.01)
    shapes, fits = objects.substitute(_obj(torus, "torus"), [objects.bounded_hull(torus.vertices, 32)], PRIM)
    assert not any(objects.is_primitive(x) for x in shapes) and fits[0]["error"] > 5e-3


def test_benchmark_objects():
    cyl = F.object_fidelity("contactdb+cylinder_small", primitives=PRIM, cfg=FAST)
    base = F.object_fidelity("contactdb+cylinder_small", cfg=FAST)
    assert base["shapes"] == {"hull": 1} and cyl["shapes"] == {"cylinder": 1}
    assert base["surface"]["p95"] > 0.5 and cyl["surface"]["p95"] < 0.2
    assert abs(base["volume"]["diff_pct"]) > 2.5 and abs(cyl["volume"]["diff_pct"]) < 1.0
    ball = F.object_fidelity("ycb+tennis_ball", primitives=PRIM, cfg=FAST)
    assert ball["n_hulls"] == 8 and ball["shapes"] == {"sphere": 1}         # 8 shell pieces -> 1 ball
    assert ball["surface"]["max"] < 1.5 and not ball["volume"]["watertight"]
    # the hulls of this open mesh make a hollow solid; the sphere restores the ball's volume
    assert ball["volume"]["collision_cm3"] == pytest.approx(ball["volume"]["convex_hull_cm3"], rel=0.03)
    mug = F.object_fidelity("ycb+mug", cfg=FAST)
    assert mug["surface"]["p95"] > 5.0 and mug["surface"]["inside"]["frac_over"] > 0.2
    assert "added" in fidelity_report.reason(mug)


def test_scene_primitives_opt_in_c_path_holds():
    hand, obj = "barrett", "contactdb+cube_medium"
    nominal = sim.make_scene(hand, obj)
    prim = sim.make_scene(hand, obj, primitives=objects.PrimitiveConfig())
    m0, m1 = nominal.mj_model, prim.mj_model
    g0 = np.flatnonzero(m0.geom_bodyid == nominal.obj_body)
    g1 = np.flatnonzero(m1.geom_bodyid == prim.obj_body)
    assert list(m0.geom_type[g0]) == [7] and list(m1.geom_type[g1]) == [6]   # mesh -> box
    for f in ("geom_contype", "geom_conaffinity", "geom_friction", "geom_condim"):
        assert np.array_equal(getattr(m0, f)[g0], getattr(m1, f)[g1]), f
    assert nominal.primitives is None and nominal.collision_primitives == ()
    assert prim.obj_mass == nominal.obj_mass
    with np.load("tests/fixtures/sim_hold_barrett_cube_medium.npz") as z:
        q = z["q"].astype(np.float32)
    r0 = sim.evaluate(nominal, None, q, backend="c", nthread=1)
    r1 = sim.evaluate(prim, None, q, backend="c", nthread=1)
    assert r0.success[0] and r1.success[0]
    assert abs(r1.displacement[0] - r0.displacement[0]) < 2e-3
    with pytest.raises(ValueError, match="backend='c'"):
        prim.mjx_model


def test_cli(tmp_path, capsys):
    from mango_jax.objects import cli
    out_j, out_m = tmp_path / "f.json", tmp_path / "f.md"
    argv = ["fidelity", "contactdb+cube_small", "--json", str(out_j), "--markdown", str(out_m),
            "--config.fidelity.n_surface=2000", "--config.fidelity.n_volume=20000"]
    assert cli.main(argv) == 0
    doc = json.loads(out_j.read_text())
    assert [(r["decomposition"], r["mode"]) for r in doc["runs"]] == [("default", "hulls"),
                                                                      ("default", "primitives")]
    hulls, prims = (r["objects"][0] for r in doc["runs"])
    assert hulls["shapes"] == {"hull": 1} and prims["shapes"] == {"box": 1}
    assert prims["surface"]["max"] < 1e-3 and doc["config"]["fidelity"]["n_surface"] == 2000
    assert "| contactdb+cube_small | yes | 1h |" in out_m.read_text()
    outs = ["--json", str(out_j), "--markdown", str(out_m)]
    for bad, msg in ((["ycb+nope"], "unknown object"),
                     (["contactdb+cube_small", "--config.fidelity.nope=1"], "unknown config key"),
                     (["contactdb+cube_small", "--modes", "hulls,bogus"], "--modes"),
                     (["contactdb+cube_small", "--decompositions", "x"], "unknown decomposition")):
        assert cli.main(["fidelity", *bad, *outs]) == 2
        assert msg in capsys.readouterr().err
    assert cli.main(["fidelity", "contactdb+cube_small", "--json", "/proc/no/f.json",
                     "--markdown", str(out_m)]) == 2


def test_excess_catches_a_primitive_reaching_into_free_space():
    from mango_jax.objects import primitives as P
    box = trimesh.creation.box([0.04, 0.04, 0.04])
    inscribed = S.CollisionPrimitive.make("sphere", [0, 0, 0], np.eye(3), [0.02])
    poking = S.CollisionPrimitive.make("sphere", [0.01, 0, 0], np.eye(3), [0.015])   # 5 mm out in +x
    assert P.excess(inscribed, [box], box, tol=1e-3) == 0.0
    e = P.excess(poking, [box], box, tol=1.0)             # tol 1 m: the full maximum
    assert 4e-3 < e <= 5e-3 + 1e-6
    assert P.excess(poking, [box], box, tol=1e-3) > 1e-3   # early exit still reports a miss


def test_cli_report_from_json(tmp_path):
    from mango_jax.objects import cli
    out_j, out_m = tmp_path / "f.json", tmp_path / "f.md"
    assert cli.main(["fidelity", "contactdb+pyramid_small", "--modes", "hulls", "--json", str(out_j),
                     "--markdown", str(out_m), "--config.fidelity.n_surface=500",
                     "--config.fidelity.n_volume=5000"]) == 0
    again = tmp_path / "again.md"
    assert cli.main(["fidelity", "--from-json", str(out_j), "--markdown", str(again)]) == 0
    assert again.read_text() == out_m.read_text()
