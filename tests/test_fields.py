"""Interaction fields (Mahalanobis / Euclidean), normal offsets and the log-L1 loss against NumPy,
on a committed object's Gaussians and a committed grasp's keypoints."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mango_jax import dataset, fields, gaussians
from mango_jax.hands import handmodel
from mango_jax.dataset import field_data as fd

OBJ = "contactdb+alarm_clock"


@pytest.fixture(scope="module")
def prims():
    p, _ = gaussians.load_npz(fd.primitives_path(OBJ))
    return p


@pytest.fixture(scope="module")
def grasp_points():
    hm = handmodel.hand_model("allegro")
    z = dataset.load_grasps("allegro")
    q = z["q"][np.asarray(z["object"]) == OBJ][:2]
    return np.asarray(fd.grasp_keypoints(hm, q))            # [2, N, 3]


def test_quaternion_matrices_match_scipy(prims):
    q = np.asarray(prims.quats)
    ref = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()
    np.testing.assert_allclose(fields.quat_wxyz_to_mat(q), ref, atol=1e-6)
    # Column 0 is the outward normal axis in the committed primitives.
    np.testing.assert_allclose(ref[:, :, 0], prims.normals, atol=1e-4)


def test_mahalanobis_field_matches_numpy_inverse_covariance(prims, grasp_points):
    ps = fields.primitive_set(prims)
    p = grasp_points[0]
    got = np.asarray(fields.field(jnp.asarray(p), ps))
    r = fields.quat_wxyz_to_mat(prims.quats)
    cov = np.einsum("gij,gj,gkj->gik", r, np.asarray(prims.scales, np.float64) ** 2, r)
    inv = np.linalg.inv(cov)
    d = p[:, None, :].astype(np.float64) - np.asarray(prims.means)[None]
    ref = np.sqrt(np.einsum("ngi,gij,ngj->ng", d, inv, d))
    assert got.shape == (p.shape[0], prims.means.shape[0])
    np.testing.assert_allclose(got, ref, rtol=2e-3, atol=1e-3)
    # Plates: a point 1 sigma_0 along the normal of primitive 0 is at M = 1 from it; the same
    # distance in the tangent plane costs sigma_0 / sigma_1 < 1.
    mu, n, t = np.asarray(prims.means[0]), r[0, :, 0], r[0, :, 1]
    s = float(prims.scales[0, 0])
    m2 = np.asarray(fields.field(jnp.asarray(np.stack([mu + s * n, mu + s * t])), ps))[:, 0]
    assert m2[0] == pytest.approx(1.0, rel=1e-3)
    assert m2[1] == pytest.approx(s / float(prims.scales[0, 1]), rel=1e-3)


def test_euclidean_field_and_batch(prims, grasp_points):
    ps = fields.primitive_set(prims)
    got = np.asarray(jax.vmap(lambda x: fields.field(x, ps, "euclidean"))(jnp.asarray(grasp_points)))
    ref = np.linalg.norm(grasp_points[:, :, None] - np.asarray(prims.means)[None, None], axis=-1)
    np.testing.assert_allclose(got, ref, rtol=1e-5, atol=1e-6)
    with pytest.raises(ValueError, match="unknown field kind"):
        fields.field(jnp.asarray(grasp_points[0]), ps, "cosine")


def test_normal_offsets_and_log_l1(prims, grasp_points):
    ps = fields.primitive_set(prims)
    p = jnp.asarray(grasp_points[0])
    m = fields.field(p, ps)
    s = np.asarray(fields.normal_offsets(p, ps, m))
    j = np.argmin(np.asarray(m), axis=1)
    ref = np.sum((grasp_points[0] - np.asarray(prims.means)[j]) * np.asarray(prims.normals)[j], axis=1)
    np.testing.assert_allclose(s, ref, atol=1e-6)
    # A grasp touches the object: some keypoint lies within 5 mm of its nearest plate's face.
    assert np.min(np.abs(s)) < 5e-3
    pred, target = np.asarray(m) * 1.5, np.asarray(m)
    w = np.linspace(0.5, 1.5, p.shape[0])
    ref_l = np.mean(w[:, None] * np.abs(np.log1p(pred) - np.log1p(target)))
    assert float(fields.log_l1(jnp.asarray(pred), jnp.asarray(target), jnp.asarray(w))) == \
        pytest.approx(ref_l, rel=1e-5)


def test_primitive_set_rejects_bad_input(prims):
    bad = prims._replace(means=np.asarray(prims.means).copy())
    bad.means[3, 1] = np.nan
    with pytest.raises(ValueError, match="means contains NaN"):
        fields.primitive_set(bad, label="obj.npz")
    short = prims._replace(means=prims.means[:10])
    with pytest.raises(ValueError, match=r"obj.npz.quats: expected shape \(10, 4\)"):
        fields.primitive_set(short, label="obj.npz")
    half = type(prims)(*(np.asarray(a)[:128] for a in prims))
    with pytest.raises(ValueError, match="built for G=256"):
        fields.primitive_set(half, label="obj.npz", expect_g=256)
