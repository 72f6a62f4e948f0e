"""Hands: conversion, FK against MuJoCo C and yourdfpy, keypoints, bad input. Real hands only."""
from __future__ import annotations

import filecmp
import re
import shutil
from pathlib import Path

import jax
import mujoco
import numpy as np
import pytest
import yourdfpy
from scipy.spatial.transform import Rotation

from mango_jax import assets, hands
from mango_jax.hands import kinematics
from mango_jax.hands.urdf import HandError

HANDS = ["shadowhand", "allegro", "barrett", "sharpawave"]
SHARED_HANDS = assets.asset_root() / "hands"
COMMITTED = Path(__file__).resolve().parent.parent / "hands_mjcf"   # the committed conversions


@pytest.fixture(scope="module")
def fk_batch():
    return jax.jit(jax.vmap(kinematics.fk, in_axes=(None, 0)))


def test_every_shared_hand_is_converted():
    assert set(assets.list_hands()) <= set(hands.list_hands())
    assert set(HANDS) <= set(hands.list_hands())


@pytest.mark.parametrize("name", HANDS)
def test_q_is_qpos_in_urdf_order(name):
    hand = hands.load_hand(name)
    urdf = yourdfpy.URDF.load(str(assets.hand_urdf(name)), build_scene_graph=False, load_meshes=False)
    assert hand.joint_names[:6] == hands.WRIST_JOINTS
    assert list(hand.joint_names[6:]) == list(urdf.actuated_joint_names)
    assert hand.mj_model.nq == hand.nq == 6 + len(urdf.actuated_joint_names)
    for k, j in enumerate(hand.joint_names):
        assert hand.mj_model.jnt_qposadr[hand.mj_model.joint(j).id] == k
    # Joint limits are the URDF's.
    for k, j in enumerate(urdf.actuated_joint_names):
        lim = urdf.joint_map[j].limit
        assert hand.q_lower[6 + k] == pytest.approx(lim.lower, abs=1e-6)
        assert hand.q_upper[6 + k] == pytest.approx(lim.upper, abs=1e-6)


@pytest.mark.parametrize("name", HANDS)
def test_fk_matches_mujoco_c_and_yourdfpy(name, fk_batch):
    hand = hands.load_hand(name)
    q = np.asarray(kinematics.sample_q(jax.random.PRNGKey(1), hand, (6,)))
    xpos, xmat = map(np.asarray, fk_batch(hand.mjx_model, q))
    data = mujoco.MjData(hand.mj_model)
    urdf = yourdfpy.URDF.load(str(assets.hand_urdf(name)), load_meshes=False,
                              build_collision_scene_graph=False)
    worst_c = worst_urdf = 0.0
    for b in range(len(q)):
        data.qpos[:] = q[b]
        mujoco.mj_kinematics(hand.mj_model, data)
        worst_c = max(worst_c, np.abs(data.xpos - xpos[b]).max(),
                      np.abs(data.xmat.reshape(-1, 3, 3) - xmat[b]).max())
        # Wrist: translation, then intrinsic XYZ Euler rotation of the URDF root frame.
        wrist = np.eye(4)
        wrist[:3, :3] = Rotation.from_euler("XYZ", q[b, 3:6]).as_matrix()
        wrist[:3, 3] = q[b, :3]
        urdf.update_cfg(dict(zip(hand.joint_names[6:], q[b, 6:])))
        for link, info in hand.meta["links"].items():
            ref = wrist @ urdf.get_transform(link, urdf.base_link)
            bid = hand.mj_model.body(info["body"]).id
            pos = xpos[b, bid] + xmat[b, bid] @ np.asarray(info["pos"])
            worst_urdf = max(worst_urdf, np.abs(pos - ref[:3, 3]).max())
    assert worst_c <= 1e-5
    assert worst_urdf <= 1e-5


@pytest.mark.parametrize("name", HANDS)
def test_keypoints(name):
    hand = hands.load_hand(name)
    kp = hand.keypoints
    assert kp.local.shape == (256, 3) and kp.normal.shape == (256, 3) and kp.body.shape == (256,)
    np.testing.assert_allclose(np.linalg.norm(kp.normal, axis=1), 1.0, atol=1e-4)
    assert kp.body.min() >= 1 and kp.body.max() < hand.mj_model.nbody
    allowed = hands.keypoint_bodies(hand.mj_model.body_parentid)
    assert set(kp.body.tolist()) <= set(allowed)
    # Every fingertip (leaf body) gets keypoints: the arm chain above the palm is excluded.
    parent = hand.mj_model.body_parentid
    leaves = [b for b in allowed if not any(parent[c] == b for c in range(1, len(parent)))]
    counts = np.bincount(kp.body, minlength=len(parent))
    assert all(counts[b] >= 3 for b in leaves), {hand.mj_model.body(b).name: counts[b] for b in leaves}
    # Farthest point sampling spreads points: the minimum pairwise gap at the canonical pose is
    # far above that of 256 random surface samples would be (which collide at ~0 mm).
    q0 = hands.canonical_qpos(hand.mj_model).astype(np.float32)
    p = np.asarray(kinematics.keypoints_world(hand.mjx_model, kp, q0))
    d = np.linalg.norm(p[:, None] - p[None], axis=-1) + np.eye(256)
    assert d.min() > 2e-3
    # Batched keypoints move rigidly with the wrist.
    q = np.tile(q0, (2, 1))
    q[1, :3] = [0.1, -0.2, 0.3]
    pw = np.asarray(jax.vmap(kinematics.keypoints_world, in_axes=(None, None, 0))(
        hand.mjx_model, kp, q))
    np.testing.assert_allclose(pw[1] - pw[0], np.broadcast_to([0.1, -0.2, 0.3], (256, 3)), atol=1e-5)


@pytest.mark.parametrize("name", HANDS)
def test_body_graph_and_collision_filter(name):
    hand = hands.load_hand(name)
    m = hand.mj_model
    g = hand.body_graph
    assert g.shape == (m.nbody, m.nbody) and (g == g.T).all() and (np.diag(g) == 0).all()
    for b in range(1, m.nbody):
        assert g[b, m.body_parentid[b]] == 1
    # Hand collision geoms never collide with each other (hand-object contacts only).
    col = [i for i in range(m.ngeom) if m.geom_contype[i] or m.geom_conaffinity[i]]
    assert col
    for i in col:
        for j in col:
            assert not (m.geom_contype[i] & m.geom_conaffinity[j])
    # Fidelity was measured for every link with a surface and is reported.
    fid = [c["mean_dist_mm"] for c in hand.meta["collision"].values()]
    assert len(fid) == len(col) and max(fid) < 15.0


def test_keypoints_skip_the_arm_chain():
    # shadowhand's URDF carries a forearm and two wrist links before the palm branches.
    hand = hands.load_hand("shadowhand")
    names = {hand.mj_model.body(int(b)).name for b in hand.keypoints.body}
    assert "palm" in names and "forearm" not in names
    assert hand.meta["keypoint_bodies"][0] == "palm"
    assert hands.keypoint_bodies(hands.load_hand("allegro").mj_model.body_parentid)[0] == 1


def test_make_hands_is_reproducible(tmp_path):
    out = tmp_path / "barrett"
    hands.convert(assets.hand_urdf("barrett"), out)
    assert filecmp.cmp(out / "hand.json", COMMITTED / "barrett" / "hand.json", shallow=False)
    # The XML differs only in meshdir, which is relative to where it is written.
    new, old = [(d / "hand.xml").read_text() for d in (out, COMMITTED / "barrett")]
    pat = re.compile(r'meshdir="([^"]*)"')
    assert pat.sub("", new) == pat.sub("", old)
    assert ((out / pat.search(new).group(1)).resolve()
            == (COMMITTED / "barrett" / pat.search(old).group(1)).resolve())
    a, b = np.load(out / "keypoints.npz"), np.load(COMMITTED / "barrett" / "keypoints.npz")
    for k in a.files:
        np.testing.assert_array_equal(a[k], b[k])


def _copy_hand(tmp_path, name):
    dst = tmp_path / name
    shutil.copytree(SHARED_HANDS / name, dst)
    return dst / f"{name}.urdf"


def test_new_urdf_with_mimic_fixed_and_package_paths(tmp_path):
    """A URDF the converter has never seen: package:// meshes, a mimic joint, a fixed link."""
    urdf = _copy_hand(tmp_path, "barrett")
    text = urdf.read_text().replace('filename="meshes/', 'filename="package://barrett/meshes/')
    text = text.replace(
        '<joint name="finger_2_prox_joint" type="revolute">',
        '<joint name="finger_2_prox_joint" type="revolute">\n    '
        '<mimic joint="finger_1_prox_joint" multiplier="-1" offset="0"/>')
    text = text.replace("</robot>", '<link name="tip_marker"/><joint name="tip_fixed" type="fixed">'
                        '<parent link="finger_1_dist_link"/><child link="tip_marker"/>'
                        '<origin xyz="0.05 0 0"/></joint></robot>')
    urdf.write_text(text)
    out = hands.convert(urdf, tmp_path / "mimic_hand")
    hand = hands.load_hand(str(out))
    assert hand.meta["links"]["tip_marker"]["body"] == "finger_1_dist_link"
    assert "finger_2_prox_joint" in hand.meta["mimic"]
    i1, i2 = hand.joint_names.index("finger_1_prox_joint"), hand.joint_names.index("finger_2_prox_joint")
    q = np.asarray(kinematics.sample_q(jax.random.PRNGKey(0), hand, (4,)))
    np.testing.assert_allclose(q[:, i2], -q[:, i1], atol=1e-6)
    assert hand.mj_model.neq == 1


def test_bad_urdf_inputs(tmp_path):
    bad = tmp_path / "broken.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(HandError, match="does not parse"):
        hands.convert(bad, tmp_path / "out")
    urdf = _copy_hand(tmp_path, "allegro")
    (urdf.parent / "meshes" / "visual" / "link_3.0.obj").unlink()
    with pytest.raises(HandError, match=r"link_3\.0\.obj.*not found"):
        hands.convert(urdf, tmp_path / "out2")
    assert not (tmp_path / "out2" / "hand.xml").exists()  # nothing half-written
    flat = _copy_hand(tmp_path, "barrett")
    (flat.parent / "meshes" / "visual" / "med_link.obj").write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")
    with pytest.raises(HandError, match="no surface area"):
        hands.convert(flat, tmp_path / "out3")
    with pytest.raises(HandError, match="unknown hand 'no_such_hand'.*known hands"):
        hands.load_hand("no_such_hand")


def test_bad_q():
    hand = hands.load_hand("allegro")
    with pytest.raises(ValueError, match=r"shape \[\.\.\., 22\]"):
        hands.check_q(hand, np.zeros((3, 21)))
    q = np.zeros((2, 22))
    q[1, 4] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        hands.check_q(hand, q)
    q = np.zeros((2, 22))
    q[0, 6] = 5.0
    with pytest.raises(ValueError, match="outside its limits"):
        hands.check_q(hand, q)
