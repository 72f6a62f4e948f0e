"""synthesize (network + realisation) and the Table I driver, end to end on CPU with a tiny
release trained here on committed data: one compilation per hand, resumable files, the table."""
from __future__ import annotations

import dataclasses
import json

import jax
import numpy as np
import pytest

from mango_jax import api, fields, hands
from mango_jax.hands import handmodel
from mango_jax.eval import table1
from mango_jax.optim import RealiseConfig
from mango_jax.train import field as T

from tests.test_field_model import TINY


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    d = tmp_path_factory.mktemp("release")
    T.train(dataclasses.replace(TINY, epochs=2 * 2 / 284), d / "run", progress=False)
    return T.export_release(d / "run", d / "fm.msgpack")


def test_synthesize_compiles_once_per_hand_and_respects_limits(release):
    fm = T.load_release(release)
    hm = handmodel.hand_model("barrett")
    cfg = RealiseConfig(steps=4)
    synth = jax.jit(api.synthesize, static_argnames=("n", "cfg"))
    # jax.jit of the same function shares one cache across wrappers: count this test's entries only.
    before = synth._cache_size()
    qs = []
    for obj in ("contactdb+cube_medium", "ycb+banana"):      # two test objects, one compilation
        q, m_hat = synth(fm, hm, api.load_primitives(obj), jax.random.key(0), n=3, cfg=cfg)
        qs.append(np.asarray(q))
        assert q.shape == (3, hm.nq) and m_hat.shape == (3, hm.n_keypoints, 256)
        assert np.all(np.asarray(m_hat) >= 0)
    assert synth._cache_size() - before == 1
    hand = hands.load_hand("barrett")
    for q in qs:
        hands.check_q(hand, q)                                # joints inside their limits
    assert not np.allclose(qs[0], qs[1])


def test_synthesize_applies_the_release_sigma_floor(release):
    """A release trained with data.sigma_floor realises on the floored primitives, whatever the
    caller passes: the same grasps as the floor-free model given floored primitives."""
    fm = T.load_release(release)
    floored = fm.replace(cfg=dataclasses.replace(fm.cfg, data=dataclasses.replace(fm.cfg.data, sigma_floor=0.003)))
    hm = handmodel.hand_model("barrett")
    cfg = RealiseConfig(steps=4)
    synth = jax.jit(api.synthesize, static_argnames=("n", "cfg"))
    prims = api.load_primitives("contactdb+cube_medium")
    assert float(prims.sigma.min()) < 0.003                  # the fits are thinner than the floor
    thick = fields.with_sigma_floor(prims, 0.003)
    assert float(thick.sigma.min()) == pytest.approx(0.003)
    np.testing.assert_array_equal(np.asarray(thick.mu), np.asarray(prims.mu))
    # through for_jit, as table1 calls it: the reduced static config keeps the floor
    q_a, m_a = synth(T.for_jit(floored), hm, prims, jax.random.key(0), n=3, cfg=cfg)
    q_b, m_b = synth(fm, hm, thick, jax.random.key(0), n=3, cfg=cfg)
    np.testing.assert_allclose(np.asarray(q_a), np.asarray(q_b), atol=1e-6)
    np.testing.assert_allclose(np.asarray(m_a), np.asarray(m_b), rtol=1e-5, atol=1e-6)
    q_c, _ = synth(fm, hm, prims, jax.random.key(0), n=3, cfg=cfg)
    assert not np.allclose(np.asarray(q_c), np.asarray(q_a))   # the floor changes the grasps


def test_synthesize_restarts_keep_the_lowest_energy_draw(release):
    """restarts = K realises each grasp from K (q0, z) draws, the first being the single-start
    grasp, and keeps the lowest final energy: never above the single start's, equal to it where
    the first draw is kept, and below it on at least one grasp of three."""
    from mango_jax.optim import realise as R
    fm = T.load_release(release)
    hm = handmodel.hand_model("barrett")
    prims = api.load_primitives("contactdb+cube_medium")
    one, three = RealiseConfig(steps=4), RealiseConfig(steps=4, restarts=3)
    synth = jax.jit(api.synthesize, static_argnames=("n", "cfg"))
    # the draws' fields are predicted one at a time, so the decoder's activations stay the single
    # start's and only the realisation grows with K: 1.9x here at K = 3, against 3.2x when all K n
    # went through the decoder at once (125 GiB at n = 1,000, K = 4 on a GPU)
    temp = {c.restarts: synth.lower(fm, hm, prims, jax.random.key(0), n=3, cfg=c).compile()
            .memory_analysis().temp_size_in_bytes for c in (one, three)}   # the calls below reuse these
    assert temp[3] < 2.5 * temp[1], temp
    q1, m1 = synth(fm, hm, prims, jax.random.key(0), n=3, cfg=one)    # the other tests' compilation
    q3, m3 = synth(fm, hm, prims, jax.random.key(0), n=3, cfg=three)
    assert q3.shape == q1.shape and m3.shape == m1.shape
    energy = jax.vmap(lambda q, m: R.loss_terms(hm, prims, m, q, one)["loss"])
    e1, e3 = np.asarray(energy(q1, m1)), np.asarray(energy(q3, m3))
    assert np.all(e3 <= e1 + 1e-4 * np.abs(e1))
    first = np.all(np.isclose(np.asarray(m3), np.asarray(m1), rtol=1e-5, atol=1e-6), axis=(1, 2))
    np.testing.assert_allclose(np.asarray(q3)[first], np.asarray(q1)[first], atol=1e-5)
    assert (~first).any() and np.all(e3[~first] < e1[~first])
    hands.check_q(hands.load_hand("barrett"), np.asarray(q3))
    with pytest.raises(ValueError, match="restarts"):
        RealiseConfig(restarts=0).validate()


def test_table1_run_resumes_and_tabulates(release, tmp_path):
    cfg = table1.EvalConfig(splits=("cmap.test",), hands=("barrett",), n_per_object=2, seeds=(0, 1),
                            objects_limit=1, backends=("c",), nthread=2, release=str(release),
                            realise=RealiseConfig(steps=4))
    first = table1.run(cfg, tmp_path, progress=False)
    assert first["done"] == 2
    z = np.load(table1.result_path(tmp_path, "barrett", "cmap.test",
                                   table1.assets.split_objects("cmap.test")[0], 1))
    assert z["q"].shape == (2, 14) and z["success_c"].shape == (2,)
    assert table1.run(cfg, tmp_path, progress=False)["done"] == 0       # resumed: nothing left
    res = table1.table(tmp_path)
    row = res[("barrett", "cmap.test", "c")]
    assert row["n_objects"] == 1 and len(row["per_seed"]) == 2 and 0 <= row["mean"] <= 100
    md = table1.markdown(res, cfg)
    assert "| mango-jax | c |" in md and "MANGO-Grasp (paper)" in md
    detail = md.split("\n\n")[1].splitlines()     # the other figures: one row per (split, hand, judge)
    assert len(detail) == 3 and detail[2].startswith("| cmap.test | barrett | c | 1/1 | ")
    assert detail[2].split(" | ")[4] == f"{row['mean']:.1f}" and float(detail[2].split(" | ")[-1][:-2]) > 0
    json.dumps({"|".join(k): v for k, v in res.items()})
    # the picture draws the table's numbers, and the baseline's where one is given
    base = {("barrett", "cmap.test"): dict(mean=61.0, std=1.0)}
    drawn = table1.plot(res, cfg, tmp_path / "t1.png", base)
    assert drawn == {("cmap.test", "barrett", "c"): row["mean"], ("cmap.test", "barrett", "baseline"): 61.0}
    assert (tmp_path / "t1.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # a second judge that has reached seed 0 only: its cell covers that seed and says so, and the
    # two judges are compared on the grasps both judged (labels written here: one of two flipped)
    obj = table1.assets.split_objects("cmap.test")[0]
    p0 = table1.result_path(tmp_path, "barrett", "cmap.test", obj, 0)
    z0 = dict(np.load(p0))
    flipped = z0["success_c"].copy()
    flipped[0] = ~flipped[0]
    np.savez(p0, **z0, success_mjx=flipped, penetration_mjx=z0["penetration_c"])
    cfg2 = dataclasses.replace(cfg, backends=("c", "mjx"))
    res2 = table1.table(tmp_path, cfg2)
    assert json.dumps(res2[("barrett", "cmap.test", "c")]) == json.dumps(row)   # C: both seeds still
    mjx = res2[("barrett", "cmap.test", "mjx")]
    assert mjx["seeds"] == [0] and mjx["mean"] == pytest.approx(100 * flipped.mean())
    agree = table1.judge_agreement(tmp_path, cfg2)
    assert agree == {("barrett", "cmap.test"): dict(
        grasps=2, seeds=[0], files=1, rate_a=pytest.approx(100 * z0["success_c"].mean()),
        rate_b=pytest.approx(100 * flipped.mean()),
        diff=pytest.approx(100 * (flipped.mean() - z0["success_c"].mean())), agreement=50.0)}
    md2 = table1.markdown(res2, cfg2, None, agree).split("\n\n")
    assert "| mango-jax | mjx | " in md2[0] and "(seed 0)" in md2[0].splitlines()[3]
    assert len(md2) == 3 and md2[2].splitlines()[2].startswith("| cmap.test | barrett | 2 (0) | ")
    assert md2[2].splitlines()[2].endswith("| 50.0 |")
    assert table1.judge_agreement(tmp_path, cfg) == {}                   # one judge: nothing to compare


def test_shards_split_the_jobs_and_tabulate_together(release, tmp_path, capsys):
    """Two shards (as two GPUs' processes would) write disjoint halves; the table reads both, an
    unsharded rerun finds nothing left. A bad --shard fails before any work."""
    from mango_jax.eval import cli
    cfg = table1.EvalConfig(splits=("cmap.test",), hands=("barrett",), n_per_object=2, seeds=(0, 1, 2),
                            objects_limit=1, backends=("c",), nthread=1, release=str(release),
                            realise=RealiseConfig(steps=4))
    jobs = table1.eval_jobs(cfg)
    parts = [table1.shard_jobs(jobs, (i, 2)) for i in range(2)]
    assert sorted(parts[0] + parts[1]) == sorted(jobs) and not set(parts[0]) & set(parts[1])
    assert [table1.run(cfg, tmp_path, progress=False, shard=(i, 2))["done"] for i in range(2)] == [2, 1]
    assert table1.run(cfg, tmp_path, progress=False)["done"] == 0
    full = table1.table(tmp_path)[("barrett", "cmap.test", "c")]["per_seed"]
    assert len(full) == 3
    # `eval table` narrows the folder's config: two of the three seeds, as the folder holds them
    assert cli.main(["table", "--out", str(tmp_path), "--config.seeds=0,2"]) == 0
    sub = json.loads((tmp_path / "table1.json").read_text())["barrett|cmap.test|c"]["per_seed"]
    assert sub == pytest.approx([full[0], full[2]])
    capsys.readouterr()
    for bad in ("2/2", "1", "a/b"):
        assert cli.main(["run", "--out", str(tmp_path / "x"), "--shard", bad]) == 2
        assert "shard" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_table1_robust_columns_beside_nominal(release, tmp_path):
    cfg = table1.EvalConfig(splits=("cmap.test",), hands=("barrett",), n_per_object=3, seeds=(0,),
                            objects_limit=1, backends=("c",), nthread=2, release=str(release),
                            realise=RealiseConfig(steps=4), robust=True)
    table1.run(cfg, tmp_path, progress=False)
    z = np.load(table1.result_path(tmp_path, "barrett", "cmap.test",
                                   table1.assets.split_objects("cmap.test")[0], 0))
    assert z["robust_c"].dtype == bool and z["robust_c"].shape == (3,)
    assert not (z["robust_c"] & ~z["success_c"]).any()              # robust implies nominal success
    row = table1.table(tmp_path)[("barrett", "cmap.test", "c")]
    assert row["robust_mean"] == pytest.approx(100 * z["robust_c"].mean())
    assert row["robust_mean"] <= row["mean"]
    columns, rows = table1.table_rows(table1.table(tmp_path), cfg)
    assert [r[1] for r in rows[:2]] == ["c", "c, robust"] and all(len(r) == len(columns) for r in rows)


def test_table1_robust_is_added_to_files_judged_without_it(release, tmp_path):
    cfg = table1.EvalConfig(splits=("cmap.test",), hands=("barrett",), n_per_object=2, seeds=(0, 1),
                            objects_limit=1, backends=("c",), nthread=2, release=str(release),
                            realise=RealiseConfig(steps=4))
    table1.run(cfg, tmp_path, progress=False)
    path = table1.result_path(tmp_path, "barrett", "cmap.test", table1.assets.split_objects("cmap.test")[0], 0)
    before = dict(np.load(path))
    assert "robust_c" not in before
    # robust labels for seed 0 only (a run cut short): the other seed's file is left as it was
    stats = table1.run(dataclasses.replace(cfg, robust=True, seeds=(0,)), tmp_path, progress=False)
    assert stats["rejudged"] == 1 and stats["done"] == 0
    after = dict(np.load(path))
    np.testing.assert_array_equal(after["q"], before["q"])           # the grasps are not redrawn
    assert after["robust_c"].shape == (2,) and not (after["robust_c"] & ~after["success_c"]).any()
    assert "robust_c" not in np.load(str(path).replace("_s0", "_s1"))
    # the table over both seeds: nominal over both, robust over the seed that has it, and says so
    row = table1.table(tmp_path, cfg)[("barrett", "cmap.test", "c")]
    assert len(row["per_seed"]) == 2 and row["robust_seeds"] == [0]
    assert row["robust_per_seed"] == pytest.approx([100 * after["robust_c"].mean()])
    _, rows = table1.table_rows(table1.table(tmp_path, cfg), cfg)
    assert rows[1][1] == "c, robust" and rows[1][2].endswith("(seed 0)") and "seed" not in rows[0][2]


def test_mjx_judging_groups_files_of_one_hand_up_to_the_batch():
    """MJX judges several objects' files in one batch: runs of one hand, each at most ``batch``
    grasps unless a single file is larger; every file exactly once, in order."""
    def item(hand, n):
        return (hand, "cmap.test", f"o{n}", 0, ["mjx"], {"q": np.zeros((n, 3))})
    items = [item("barrett", 100), item("barrett", 100), item("barrett", 300), item("allegro", 50),
             item("allegro", 500), item("allegro", 20)]
    groups = table1._mjx_groups(items, 250)
    assert [[len(i[-1]["q"]) for i in g] for g in groups] == [[100, 100], [300], [50], [500], [20]]
    assert all(len({i[0] for i in g}) == 1 for g in groups)
    assert [i for g in groups for i in g] == items
    assert table1._mjx_groups([], 250) == []


def test_c_judges_every_file_before_the_mjx_batches(tmp_path, monkeypatch):
    """With both judges asked for, every file gets its C label before MJX batches start, so a
    deadline that cuts the MJX part short leaves the C column complete. The judges themselves
    are replaced by stand-ins (both are tested on the real scenes elsewhere): this is the order."""
    from mango_jax import sim
    cfg = table1.EvalConfig(splits=("cmap.test",), hands=("barrett",), seeds=(0,), backends=("c", "mjx"))
    jobs = [("barrett", "cmap.test", o, 0) for o in table1.assets.split_objects("cmap.test")[:2]]

    def fresh():
        for j in jobs:
            table1._write(table1.result_path(tmp_path, *j),
                          dict(q=np.zeros((3, 4), np.float32), sim_config=np.asarray(table1.sim_signature())))

    def result(n, b):
        return sim.SimResult(success=np.arange(n) % 2 == 0, displacement=np.zeros(n), contact_count=np.zeros(n, int),
                             penetration=np.zeros(n), diverged=np.zeros(n, bool), directions=np.ones((n, 1)), backend=b)
    calls, clock = [], [0.0]

    def judge(cfg_, scene, q, b):
        calls.append(b)
        clock[0] += 1.0
        return table1._judge_arrays(result(len(q), b), b, 0.0)

    monkeypatch.setattr(table1, "_judge", judge)
    monkeypatch.setattr(table1.sim, "make_scene", lambda h, o, c=sim.SimConfig(): (h, o, c))
    chunks = []

    def evaluate_many(scenes, qs, backend):
        calls.append(backend)
        chunks.extend(sc[2].chunk for sc in scenes)
        return [result(len(q), backend) for q in qs]

    monkeypatch.setattr(table1.sim, "evaluate_many", evaluate_many)
    monkeypatch.setattr(table1.time, "monotonic", lambda: clock[0])
    fresh()
    assert table1.add_judges(cfg, tmp_path, jobs, progress=False) == 2
    assert calls == ["c", "c", "mjx"]                  # one MJX batch for both files, after C
    assert chunks == [cfg.mjx_batch] * 2               # ... in one compiled call, not SimConfig.chunk's
    assert sim.SimConfig().chunk < cfg.mjx_batch
    for j in jobs:
        z = np.load(table1.result_path(tmp_path, *j))
        assert {"success_c", "success_mjx"} <= set(z.files) and z["success_c"].tolist() == [True, False, True]
        assert z["displacement_mjx"].shape == z["success_mjx"].shape and z["displacement_mjx"].dtype == np.float32
    fresh()
    calls.clear()
    table1.add_judges(cfg, tmp_path, jobs, progress=False, deadline=clock[0] + 1.5)   # passes during C
    assert calls == ["c", "c"]
    for j in jobs:
        assert {"success_c"} <= set(np.load(table1.result_path(tmp_path, *j)).files)
        assert "success_mjx" not in np.load(table1.result_path(tmp_path, *j)).files
