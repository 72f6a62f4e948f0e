"""Table II: the ablation registry's configs, primitives at other budgets G, and the driver end to
end on a tiny config (two variants, one hand, one object per split, the C judge), resumed."""
from __future__ import annotations

import dataclasses
import json
import time

import numpy as np
import pytest

from mango_jax import api, assets, gaussians
from mango_jax.dataset import field_data as fd
from mango_jax.eval import ablations as A
from mango_jax.eval import table1
from mango_jax.eval import table2 as T2
from mango_jax.optim import RealiseConfig
from mango_jax.train import field as F

from tests.test_field_model import OBJECTS, TINY

EVAL = table1.EvalConfig(splits=("cmap.test", "ycb_novel.test"), hands=("barrett",), n_per_object=2,
                         seeds=(0,), objects_limit=1, backends=("c",), nthread=2,
                         realise=RealiseConfig(steps=4))
CFG = T2.AblationConfig(train=TINY, eval=EVAL)


def test_registry_configs_per_variant():
    base = TINY
    assert A.train_config(A.get("full"), base) == base          # the full model is the base itself
    assert A.get("g256") is A.get("full")
    nokin = A.train_config(A.get("nokin"), base)
    assert nokin.encoder == "nokin" and F.encoder_path(nokin).name == "robot_encoder_nokin.msgpack"
    euc = A.get("euclidean")
    assert A.train_config(euc, base).fields == "euclidean"
    r = A.eval_config(euc, EVAL, "x.msgpack").realise
    assert (r.field, r.pen_nearest, r.steps) == ("euclidean", "euclidean", 4)     # base realise kept
    assert A.eval_config(A.get("full"), EVAL, "x.msgpack").realise.field == "mahalanobis"
    assert A.train_config(A.get("pointcloud"), base).data.objects == "pointcloud"
    assert A.train_config(A.get("meshfit"), base).data.objects == "meshfit"
    for g in (64, 128, 512):
        c = A.train_config(A.get(f"g{g}"), base)
        assert c.data.primitives_g == g and c.fields == "mahalanobis" and c.encoder == "full"
        assert fd.config_primitives_path("o", c.data).parent.name == f"g{g}"
    for mm in (2, 5):      # the thickness floors keep the Gaussians and the field kind
        c = A.train_config(A.get(f"floor{mm}mm"), base)
        assert c.data.sigma_floor == mm / 1000 and c.data.objects == "gaussians" and c.fields == "mahalanobis"
    assert [v.name for v in A.select("g512,full")] == ["full", "g512"]
    with pytest.raises(ValueError, match="unknown ablation variant"):
        A.get("nope")
    assert A.get("full").paper["cmap.test"][0] == 97.59 and not A.get("g64").paper


def _fake_budget(root, names, g):
    """A G-primitive set from the committed fits' first g (plumbing only, not a fit)."""
    for n in names:
        p, _ = gaussians.load_npz(fd.primitives_path(n))
        gaussians.save_npz(root / f"g{g}" / f"{n}.npz", gaussians.Primitives(*(np.asarray(a)[:g] for a in p)),
                           name=n)


def test_primitives_of_another_budget_are_read_by_config(tmp_path):
    _fake_budget(tmp_path, OBJECTS, 32)
    prims = fd.load_primitives(list(OBJECTS), root=tmp_path, g=32)
    assert prims.mu.shape == (2, 32, 3)
    assert api.load_primitives(OBJECTS[0], g=32, root=tmp_path).mu.shape == (32, 3)
    with pytest.raises(FileNotFoundError, match="gaussians budgets --budgets 64"):
        fd.load_primitives([OBJECTS[0]], root=tmp_path, g=64)
    base = dataclasses.replace(TINY, data=dataclasses.replace(TINY.data, primitives_root=str(tmp_path)))
    with pytest.raises(FileNotFoundError, match="budgets --budgets 64"):     # before any training
        T2.check_primitives(dataclasses.replace(CFG, train=base), [A.get("g64")])
    cfg = A.train_config(A.get("g64"), base)
    data = F.load_data(dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, primitives_g=32)))
    assert data.prims.mu.shape[1] == 32


def test_budgets_fit_one_object_and_resume(tmp_path):
    from mango_jax.gaussians import cli
    tiny = ["--config.render.size=16", "--config.render.n_views=4", "--config.render.tile=8",
            "--config.render.tile_k=16", "--config.densify.iters=8", "--config.densify.capacity=128",
            "--config.densify.init_points=48", "--config.densify.densify_from=2",
            "--config.densify.densify_until=6", "--config.densify.densify_every=2",
            "--config.densify.opa_warmup=2", "--config.refine.iters=4", "--config.refine.n_samples=512"]
    args = ["budgets", "contactdb+cube_small", "--budgets", "64", "--out", str(tmp_path)] + tiny
    assert cli.main(args) == 0
    f = tmp_path / "g64" / "contactdb+cube_small.npz"
    p, info = gaussians.load_npz(f)
    assert p.means.shape == (64, 3) and info["meta"]["config"]["select"]["budget"] == 64
    assert info["meta"]["n_filled"] == max(0, 64 - info["meta"]["n_active"])
    mtime = f.stat().st_mtime_ns
    t = time.perf_counter()
    assert cli.main(args) == 0                                    # resumed: nothing refitted
    assert f.stat().st_mtime_ns == mtime and time.perf_counter() - t < 30
    assert cli.main(args[:-1] + ["--config.refine.n_samples=256"]) == 2     # another config refuses


def test_driver_runs_two_variants_resumes_and_tabulates(tmp_path, capsys):
    from mango_jax.eval import cli
    out = tmp_path / "abl"
    # full and nokin differ only in the encoder release: one compilation of each step serves both
    status = T2.run(CFG, out, ["full", "nokin"], progress=False)
    assert status == {"full": "done", "nokin": "done"}
    for name in ("full", "nokin"):
        assert T2.release_path(out, name).is_file()
        z = np.load(table1.result_path(out / name / "eval", "barrett", "ycb_novel.test",
                                       assets.split_objects("ycb_novel.test")[0], 0))
        assert z["q"].shape == (2, 14) and z["success_c"].shape == (2,)
    assert F.load_release(T2.release_path(out, "nokin")).cfg.encoder == "nokin"
    runs = (out / "full" / "train_runs.jsonl").read_text().splitlines()
    # resumed: nothing is trained or judged again
    assert T2.run(T2.resolve_config(out), out, ["full", "nokin"], progress=False) == status
    assert (out / "full" / "train_runs.jsonl").read_text().splitlines() == runs
    # a judge missing from a finished file is added to it (e.g. MJX after a C-only pass)
    f = table1.result_path(out / "nokin" / "eval", "barrett", "cmap.test", assets.split_objects("cmap.test")[0], 0)
    arrays = dict(np.load(f))
    np.savez(f, **{k: a for k, a in arrays.items() if not k.endswith("_c")})
    T2.release_path(out, "nokin").unlink()          # judged in full: the release is not needed again
    assert T2.run(T2.resolve_config(out), out, ["nokin"], progress=False) == {"nokin": "done"}
    assert not T2.release_path(out, "nokin").exists()
    np.testing.assert_array_equal(np.load(f)["success_c"], arrays["success_c"])
    with pytest.raises(ValueError, match="eval.n_per_object"):
        T2.resolve_config(out, {"eval.n_per_object": "3"})
    # the table: both rows, training time and the validation curve beside the success rates
    t = T2.table(out)
    assert list(t["variants"]) == ["full", "nokin"]
    v = t["variants"]["nokin"]
    assert v["encoder"] == "nokin" and v["train"]["wall_s"] > 0 and v["train"]["final_val"]["l_reg"] >= 0
    cell = v["summary"]["cmap.test|c|nominal"]["seen_avg"]
    assert cell["n_hands"] == 1 and 0 <= cell["mean"] <= 100
    oracle = {"hands": [{"hand": "barrett", "n": 2, "kp_err_mm": {"mean": 4.0},
                         "sim": {"success_rate": 0.5, "success_rate_q_star": 1.0}}]}
    (out / "nokin" / "oracle.json").write_text(json.dumps(oracle))   # realise_oracle.py --variant's record
    assert T2.table(out)["variants"]["nokin"]["oracle"]["success"] == 50.0
    # robust labels in the files (table1.add_robust's key) give nokin a robust row (labels set by
    # hand here: this checks the tabulation, not the judge)
    arrays = dict(np.load(f))
    arrays["robust_c"] = np.array([True, False])
    np.savez(f, **arrays)
    robust = T2.table(out)["variants"]["nokin"]["summary"]["cmap.test|c|robust"]["seen_avg"]
    assert robust["mean"] == pytest.approx(50.0) and robust["n_hands"] == 1
    assert T2.table(out)["variants"]["full"]["summary"]["cmap.test|c|robust"]["seen_avg"] is None
    record, fig = tmp_path / "rec.json", tmp_path / "fig" / "curves.png"
    fig.parent.mkdir()
    assert cli.ablations_main(["table", "--out", str(out), "--record", str(record), "--figure", str(fig)]) == 0
    md = capsys.readouterr().out
    assert "| full | c |" in md and "| nokin | c |" in md and "89.14 / 77.53" in md
    # the robust row follows its variant's nominal row, which names it; only nokin has one
    assert md.count("|  | c, robust | 50.0 +- 0.0 (1/3 hands) |") == 1
    assert md.index("| nokin | c |") < md.index("| c, robust |")
    rec = json.loads(record.read_text())
    assert len(rec["rows"]) == 3 and all(len(r) == len(rec["columns"]) for r in rec["rows"])
    # the picture goes where it is asked for, once
    assert fig.stat().st_size > 1000 and not (out / "curves.png").exists()
    assert cli.ablations_main(["table", "--out", str(out)]) == 0
    assert (out / "curves.png").stat().st_size > 1000


def test_driver_stops_at_the_deadline(tmp_path):
    status = T2.run(CFG, tmp_path, ["nokin"], deadline=time.monotonic() - 1, progress=False)
    assert status == {"nokin": "training: no time left"} and not T2.release_path(tmp_path, "nokin").exists()


def test_ordering_notes_name_the_pairs_the_paper_orders_otherwise():
    cell = lambda m: {"seen_avg": {"mean": m, "std": 0.0, "n_hands": 3, "of_hands": 3, "complete": True}}
    v = lambda name, m: dict(paper=A.get(name).paper, fields="mahalanobis", oracle=None,
                             train={"final_val": {"contact_err": 1.5}}, summary={"cmap.test|c|nominal": cell(m)})
    t = dict(splits=["cmap.test"], backends=["c"],
             variants={"full": v("full", 60.0), "nokin": v("nokin", 50.0), "meshfit": v("meshfit", 55.0)})
    notes = T2.ordering_notes(t)        # the paper has nokin 89.14 above meshfit 84.16
    assert len(notes) == 1 and notes[0].startswith("cmap.test seen avg (c): meshfit 55.0 above nokin 50.0")
    assert "val contact err 1.5" in notes[0] and "no oracle run" in notes[0]
    # robust cells get their own row under the nominal one
    robust = dict(t, unseen=["sharpawave"], variants={"full": dict(v("full", 60.0), train=dict(
        final_val=None, wall_s=None, steps_per_s=None))})
    robust["variants"]["full"]["summary"]["cmap.test|c|robust"] = cell(20.0)
    _, rows = T2.table_rows(robust)
    assert [r[1] for r in rows] == ["c", "c, robust"] and rows[1][2].startswith("20.0")
    # a synthesis-only pass (judged later, elsewhere) has no judge to order by
    assert T2.ordering_notes(dict(t, backends=[])) == []
    # its table still has one row per variant: the training columns, no success cells
    unjudged = dict(t, backends=[], unseen=["sharpawave"])
    for v in unjudged["variants"].values():
        v["train"] = dict(final_val={"l_reg": 0.5, "contact_err": 1.5}, wall_s=60.0, steps_per_s=40.0)
    _, rows = T2.table_rows(unjudged)
    assert [r[0] for r in rows] == ["full", "nokin", "meshfit"] and {r[1] for r in rows} == {"-"}
    assert rows[0][2:4] == ["-", "-"] and rows[0][4] == "1.0" and rows[0][6].startswith("0.5000")


def test_eval_phase_waits_for_a_release(tmp_path):
    assert T2.run(CFG, tmp_path, "nokin", phase="eval", progress=False) == {"nokin": "not trained"}
    with pytest.raises(ValueError, match="phase"):
        T2.run(CFG, tmp_path, "nokin", phase="both")


def test_robust_average_takes_the_seeds_every_hand_has():
    """table1.table gives robust over the seeds whose every object has labels (robust_seeds);
    Table II's seen average then averages the seeds every hand has, and its cell names them."""
    row = lambda nom, rob, seeds: dict(per_seed=nom, robust_per_seed=rob, robust_seeds=seeds,
                                       n_objects=10, n_expected=10)
    res = {("a", "cmap.test", "c"): row([50.0, 52.0, 54.0], [20.0, 24.0], [0, 2]),
           ("b", "cmap.test", "c"): row([60.0, 62.0, 64.0], [30.0, 31.0, 32.0], [0, 1, 2])}
    r = T2._avg(res, ["a", "b"], "cmap.test", "c", "robust_")
    assert r["per_seed"] == pytest.approx([25.0, 28.0]) and r["seeds_subset"] == [0, 2]
    assert T2._cell(r) == "26.5 +- 1.5 (seeds 0,2)"
    nominal = T2._avg(res, ["a", "b"], "cmap.test", "c", "")
    assert nominal["per_seed"] == pytest.approx([55.0, 57.0, 59.0]) and nominal["seeds_subset"] is None
    assert T2._cell(nominal) == "57.0 +- 1.6"
    res[("a", "cmap.test", "c")]["robust_seeds"], res[("a", "cmap.test", "c")]["robust_per_seed"] = [1], [22.0]
    res[("b", "cmap.test", "c")].update(robust_seeds=[0], robust_per_seed=[30.0])
    assert T2._avg(res, ["a", "b"], "cmap.test", "c", "robust_") is None     # no seed in common
