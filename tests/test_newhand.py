"""A hand and an object made by the test (tests/handgen.py): glb / dae meshes, a mimic coupling whose
limits disagree, a box mesh; conversion, feasible sampling, ``mango grasp`` end to end, the
encoder's CLI on a hand outside the split, and ``gaussians fit`` / ``quality`` on a mesh path."""
import json

import jax
import mujoco
import numpy as np
import pytest

from handgen import DISTAL_LIMIT, box_object, three_finger_hand
from mango_jax import hands
from mango_jax.hands import kinematics


@pytest.fixture(scope="module")
def glb_hand(tmp_path_factory):
    root = tmp_path_factory.mktemp("newhand")
    urdf = three_finger_hand(root / "urdf", mesh_ext="glb")
    out = hands.convert(urdf, root / "converted" / "testhand")
    return urdf, out


def test_glb_hand_converts_and_loads(glb_hand):
    urdf, out = glb_hand
    meta = json.loads((out / "hand.json").read_text())
    assert len(meta["converted_meshes"]) == 2          # palm and phalanx, each converted once
    stls = sorted((out / "meshes").glob("*.stl"))
    assert len(stls) == 2 and not list(urdf.parent.rglob("*.stl"))   # nothing beside the URDF
    m = mujoco.MjModel.from_xml_path(str(out / "hand.xml"))          # relative meshdir resolves
    assert m.nmesh == 2 and m.nq == 12
    hand = hands.load_hand(str(out))
    hand.spec(visual=True).compile()
    # A second conversion reuses the cached STLs (same content hash, same files).
    before = {p: p.stat().st_mtime_ns for p in stls}
    hands.convert(urdf, out)
    assert {p: p.stat().st_mtime_ns for p in stls} == before


def test_sampled_q_feasible_and_bad_row_named(glb_hand):
    hand = hands.load_hand(str(glb_hand[1]))
    q = np.asarray(kinematics.sample_q(jax.random.PRNGKey(0), hand, (1000,)))
    j = q[:, 6:]
    assert np.all(j >= hand.q_lower[6:] - 1e-6) and np.all(j <= hand.q_upper[6:] + 1e-6)
    for idx, leader, mult, off in hand.mimic:
        np.testing.assert_allclose(q[:, idx], mult * q[:, leader] + off, atol=1e-6)
    hands.check_q(hand, q)
    bad = q[:5].copy()
    f = hand.joint_names.index("f1_distal")
    bad[3, f - 1] = bad[3, f] = DISTAL_LIMIT[1] + 0.2      # leader legal, its follower not
    with pytest.raises(ValueError, match=r"row 3: joint 'f1_distal'.*1\.2000.*project_q"):
        hands.check_q(hand, bad)


def test_mango_grasp_end_to_end(tmp_path):
    from mango_jax.cli import main
    urdf = three_finger_hand(tmp_path / "hand", mesh_ext="glb")
    mesh = box_object(tmp_path / "box.stl")
    out = tmp_path / "out"
    rc = main(["grasp", "--hand", str(urdf.parent), "--object", str(mesh), "-n", "3",
               "--out", str(out), "--preset", "tiny"])
    assert rc == 0
    for f in ("grasps.npz", "grasps.png", "summary.json", "scenes/grasp_000.xml",
              "scenes/grasp_002.xml"):
        assert (out / f).is_file(), f
    z = np.load(out / "grasps.npz")
    n, j = 3, 6
    assert z["q"].shape == (n, 6 + j) and z["urdf_joint_values"].shape == (n, j)
    assert list(z["urdf_joint_names"]) == [f"f{i}_{p}" for i in range(3) for p in ("proximal", "distal")]
    assert z["success"].dtype == bool and z["success"].shape == (n,)
    pose = z["root_pose"]
    assert pose.shape == (n, 4, 4)
    r = pose[:, :3, :3]
    np.testing.assert_allclose(r @ r.transpose(0, 2, 1), np.broadcast_to(np.eye(3), r.shape), atol=1e-6)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-6)
    np.testing.assert_array_equal(pose[:, 3], np.broadcast_to([0, 0, 0, 1], (n, 4)))
    lim = {"proximal": (0.0, 1.4), "distal": DISTAL_LIMIT}
    for k, name in enumerate(z["urdf_joint_names"]):
        lo, hi = lim[str(name).split("_")[1]]
        assert np.all(z["urdf_joint_values"][:, k] >= lo - 1e-6)
        assert np.all(z["urdf_joint_values"][:, k] <= hi + 1e-6)
    m = mujoco.MjModel.from_xml_path(str(out / "scenes" / "grasp_001.xml"))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    np.testing.assert_allclose(d.qpos, z["q"][1], atol=1e-5)
    s = json.loads((out / "summary.json").read_text())
    assert s["n"] == n and s["hand"] == urdf.stem and 0.0 <= s["success_rate"] <= 1.0
    # Caches: a second run converts and fits nothing.
    assert main(["grasp", "--hand", str(urdf), "--object", str(mesh), "-n", "2",
                 "--out", str(out), "--preset", "tiny"]) == 0
    assert json.loads((out / "summary.json").read_text())["times_s"]["object"] < 5.0


def test_mango_grasp_bad_inputs(tmp_path, capsys):
    from mango_jax.cli import main
    mesh = box_object(tmp_path / "box.stl")
    assert main(["grasp", "--hand", str(tmp_path / "nope.urdf"), "--object", str(mesh),
                 "--out", str(tmp_path / "o")]) == 2
    assert "nope.urdf" in capsys.readouterr().err
    assert main(["grasp", "--hand", str(tmp_path), "--object", str(tmp_path / "none.stl"),
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "URDF" in err          # the hand is resolved first: a folder without a URDF
    assert main(["grasp", "--hand", str(tmp_path), "--object", str(mesh), "--restarts", "0",
                 "--out", str(tmp_path / "r")]) == 2
    assert "--restarts 0: use 1 (one start per grasp) or more" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()        # refused before anything is written


def test_dae_hand_converts(tmp_path):
    """COLLADA meshes (many published hands) convert like glb ones: trimesh reads them through
    pycollada, a declared dependency."""
    urdf = three_finger_hand(tmp_path / "urdf", mesh_ext="dae")
    out = hands.convert(urdf, tmp_path / "converted" / "daehand")
    assert len(json.loads((out / "hand.json").read_text())["converted_meshes"]) == 2
    m = mujoco.MjModel.from_xml_path(str(out / "hand.xml"))
    assert m.nmesh == 2 and m.nq == 12
    np.testing.assert_allclose(m.mesh_vert.max(0) - m.mesh_vert.min(0), [0.022, 0.09, 0.09], atol=1e-4)


def test_encoder_cli_evaluates_a_release_on_a_hand_outside_the_split(glb_hand, tmp_path, capsys):
    from mango_jax import assets
    from mango_jax.cli import main
    folder = str(glb_hand[1])
    release = str(assets.package_data("robot_encoder.msgpack"))
    out = tmp_path / "eval.json"
    assert main(["pretrain", "evaluate", "--release", release, "--hands", folder, "--pairs", "2",
                 "--out", str(out)]) == 0
    (run, per_hand), = json.loads(out.read_text()).items()
    assert run.startswith("robot_encoder.msgpack (step release") and list(per_hand) == [folder]
    m = per_hand[folder]
    assert m["K"] == 256 and m["pairs"] == 2 and 0.0 <= m["top1"] <= 1.0 and np.isfinite(m["recon_mm"])
    capsys.readouterr()
    # an unknown hand is refused before any encoder runs, naming it
    assert main(["pretrain", "evaluate", "--release", release, "--hands", "nohand",
                 "--out", str(tmp_path / "e2.json")]) == 2
    assert "unknown hand 'nohand'" in capsys.readouterr().err


def test_gaussians_fit_of_a_mesh_path_writes_under_runs_and_quality_reads_it(tmp_path, monkeypatch,
                                                                            capsys):
    """`gaussians fit MESH` (no --out) writes under ./runs, never into the package, and records the
    mesh's path, so `gaussians quality` finds the mesh again from any working directory."""
    from mango_jax.cli import main
    from mango_jax.gaussians import fit, io
    from mango_jax.gaussians.io import COMMITTED
    prim = io.load_npz(COMMITTED / "contactdb+cube_large.npz")[0]
    monkeypatch.setattr(fit, "fit_mesh", lambda mi, cfg, timings=None: timings.update(
        densify=0.0, refine=0.0, n_active=[256]) or prim)       # the CLI's paths, not the fit
    package = sorted(COMMITTED.rglob("*"))
    mesh = box_object(tmp_path / "meshes" / "box.stl")
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main(["gaussians", "fit", "../meshes/box.stl", "--preset", "cpu"]) == 0
    fits = work / "runs" / "gaussians"
    assert (fits / "box.npz").is_file() and (fits / "mesh_fitted" / "box.npz").is_file()
    assert sorted(COMMITTED.rglob("*")) == package
    assert io.load_npz(fits / "box.npz")[1]["meta"]["mesh_source"] == str(mesh.resolve())
    monkeypatch.chdir(tmp_path)
    assert main(["gaussians", "quality", "--fits", str(fits), "--json", "q.json"]) == 0
    q = json.loads((tmp_path / "q.json").read_text())["objects"]["box"]
    assert set(q) >= {"gaussians", "mesh_fitted", "point_cloud"} and q["gaussians"]["dist_mm_mean"] >= 0
    # a fit that did not record its path (an older one) is named with the fix, not a KeyError
    p, info = io.load_npz(fits / "box.npz")
    del info["meta"]["mesh_source"]
    io.save_npz(fits / "box.npz", p, name=info["name"], kind=info["kind"], meta=info["meta"])
    assert main(["gaussians", "quality", "--fits", str(fits)]) == 2
    err = capsys.readouterr().err
    assert f"{fits / 'box.npz'}: cannot load the mesh it was fitted to, 'box'" in err
    assert "gaussians fit MESH_PATH" in err and "Traceback" not in err
