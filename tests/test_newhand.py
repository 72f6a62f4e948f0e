"""A hand and an object made by the test (tests/handgen.py): glb meshes, a mimic coupling whose
limits disagree, a box mesh; conversion, feasible sampling and ``mango grasp`` end to end."""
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
