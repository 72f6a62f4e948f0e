"""Bad inputs get one clear error before any work, over the CLIs (issue 22): unwritable outputs,
malformed files, invalid config values, unknown names, stale temp files, resumes. Every bad file
is made by the test itself."""
import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from mango_jax import assets, cli
from mango_jax.assets import fileio
import handgen

FIXTURE_GRASPS = Path(__file__).parent / "fixtures" / "sim_hold_barrett_cube_medium.npz"
OBJ = "contactdb+cube_small"


def _run(argv: list[str]) -> int:
    try:
        return cli.main(argv)
    except SystemExit as e:
        return e.code if isinstance(e.code, int) else 2


@pytest.fixture
def unwritable(tmp_path):
    """A folder path no one can write into: under a read-only folder, or (root ignores modes)
    under a regular file."""
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(stat.S_IRUSR | stat.S_IXUSR | stat.S_IRGRP | stat.S_IXGRP | stat.S_IROTH | stat.S_IXOTH)
    if os.access(ro, os.W_OK):            # root: chmod does not stop writes
        blocker = tmp_path / "a_file"
        blocker.write_text("not a folder")
        target = blocker / "out"
    else:
        target = ro / "out"
    yield target
    ro.chmod(0o755)


def _cases(tmp_path: Path, bad: Path):
    urdf = handgen.three_finger_hand(tmp_path / "hand", mesh_ext="obj")
    train_obj = assets.split_objects("cmap.train")[0]
    return {
        "assets download": ["assets", "download", "--out", str(bad)],
        "hands convert": ["hands", "convert", str(urdf), "--out", str(bad)],
        "objects decompose": ["objects", "decompose", OBJ, "--out", str(bad)],
        "sim --json": ["sim", "--hand", "barrett", "--object", "contactdb+cube_medium",
                       "--grasps", str(FIXTURE_GRASPS), "--json", str(bad / "r.json")],
        "sim --render": ["sim", "--hand", "barrett", "--object", "contactdb+cube_medium",
                         "--grasps", str(FIXTURE_GRASPS), "--render", "0", "--out", str(bad)],
        "pretrain --workdir": ["pretrain", "train", "--workdir", str(bad)],
        "train --workdir": ["train", "--workdir", str(bad)],
        "gaussians fit": ["gaussians", "fit", OBJ, "--out", str(bad), "--preset", "cpu"],
        "gaussians quality": ["gaussians", "quality", "--json", str(bad / "q.json")],
        "gaussians sheet": ["gaussians", "sheet", "--png", str(bad / "s.png")],
        "eval --out": ["eval", "run", "--out", str(bad)],
        "data data": ["data", "data", "--hands", "barrett", "--objects", train_obj, "--out", str(bad)],
        "data report": ["data", "report", "--report", str(bad / "r.md")],
        "data priors": ["data", "priors", "--out", str(bad)],
        "data baseline": ["data", "baseline", "--out", str(bad)],
        "grasp --out": ["grasp", "--hand", str(urdf), "--object",
                        str(handgen.box_object(tmp_path / "box.stl")), "--out", str(bad)],
        "demo --out": ["demo", "--out", str(bad)],
    }


CASES = ["assets download", "hands convert", "objects decompose", "sim --json", "sim --render",
         "pretrain --workdir", "train --workdir", "gaussians fit", "gaussians quality",
         "gaussians sheet", "eval --out", "data data", "data report", "data priors", "data baseline",
         "grasp --out", "demo --out"]


@pytest.mark.parametrize("case", CASES)
def test_unwritable_output_fails_first_naming_the_path(case, tmp_path, unwritable, capsys):
    argv = _cases(tmp_path, unwritable)[case]
    assert _run(argv) != 0
    err = capsys.readouterr().err
    assert "cannot write" in err and str(unwritable) in err, err
    assert "Traceback" not in err


def test_read_only_folder_names_the_permissions_fix(tmp_path, monkeypatch):
    """The read-only branch, which the fixture above cannot reach as root: the probe write fails
    with EACCES and the error points at the folder's permissions."""
    import errno
    import tempfile

    def denied(*a, **k):
        raise PermissionError(errno.EACCES, "Permission denied")
    monkeypatch.setattr(tempfile, "mkstemp", denied)
    with pytest.raises(fileio.OutputPathError) as e:
        fileio.ensure_writable(tmp_path / "out", "results folder")
    assert str(e.value) == (f"cannot write the results folder at {tmp_path / 'out'} (Permission "
                            f"denied); choose a writable location or fix the permissions of "
                            f"{tmp_path / 'out'}")


def test_missing_output_parents_are_created(tmp_path):
    deep = tmp_path / "a" / "b" / "c.json"
    assert fileio.ensure_writable(deep, "results", is_dir=False) == deep
    assert deep.parent.is_dir() and not deep.exists()
    assert not list(deep.parent.iterdir())           # the write probe is gone


# every output of data priors / data baseline: (flags, the output the error names, its path
# below the bad one)
DATA_OUTPUTS = [
    (["priors", "--priors", "{bad}"], "priors folder", ""),
    (["priors", "--figures", "{bad}"], "figures folder", ""),
    (["priors", "--out", "{bad}"], "priors folder", "/priors"),
    (["baseline", "--cache", "{bad}"], "baseline cache", ""),
    (["baseline", "--candidates", "{bad}"], "candidates folder", ""),
    (["baseline", "--out", "{bad}"], "baseline cache", "/baseline"),
]


def _no_data_work(monkeypatch) -> list:
    from mango_jax.dataset import cli as dcli
    calls = []
    monkeypatch.setattr(dcli, "make_priors", lambda *a: calls.append(("priors", a)))
    monkeypatch.setattr(dcli, "run_baseline", lambda *a: calls.append(("baseline", a)))
    return calls


@pytest.mark.parametrize("flags, what, below", DATA_OUTPUTS)
def test_data_priors_and_baseline_output_under_a_file_fails_before_work(flags, what, below, tmp_path,
                                                                        monkeypatch, capsys):
    calls = _no_data_work(monkeypatch)
    blocker = tmp_path / "a_file"                  # unwritable for root too, no chmod needed
    blocker.write_text("not a folder")
    bad = blocker / "out"
    argv = ["data"] + [f.replace("{bad}", str(bad)) for f in flags]
    assert _run(argv + ([] if "--out" in flags else ["--out", str(tmp_path / "o")])) == 2
    assert capsys.readouterr().err == (f"error: cannot write the {what} at {bad}{below} (Not a "
                                       f"directory); {blocker} is a file, not a folder: choose "
                                       "another location\n")
    assert calls == []


def test_data_priors_and_baseline_create_missing_parents_before_work(tmp_path, monkeypatch):
    calls = _no_data_work(monkeypatch)
    priors, figures, cache, cand = (tmp_path / p for p in ("a/b/priors", "c/figs", "d/e/cache", "f/cand"))
    assert _run(["data", "priors", "--priors", str(priors), "--figures", str(figures),
                 "--out", str(tmp_path / "o")]) == 0
    assert _run(["data", "baseline", "--cache", str(cache), "--candidates", str(cand),
                 "--out", str(tmp_path / "o")]) == 0
    assert [c[0] for c in calls] == ["priors", "baseline"]
    assert calls[0][1][3:5] == (priors, figures) and (calls[1][1][5], calls[1][1][7]) == (cache, cand)
    for d in (priors, figures, cache, cand):          # made, and the write probe is gone
        assert d.is_dir() and list(d.iterdir()) == []


def test_data_priors_checks_every_hands_grasps_before_the_first_prior(tmp_path, capsys):
    grasps, out = tmp_path / "grasps", tmp_path / "o"
    (grasps / "barrett").mkdir(parents=True)
    np.savez(grasps / "barrett" / "contactdb+mug.npz", q=np.zeros((1, 4)))
    (grasps / "allegro").mkdir()
    (grasps / "allegro" / ".contactdb+mug.npz.k3j_9xq2.npz").write_bytes(b"torn")  # a temp only
    assert _run(["data", "priors", "--hands", "barrett", "allegro", "--grasps", str(grasps),
                 "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        f"error: no grasps of hand(s) ['allegro'] under {grasps}; run `python -m mango_jax data "
        "data --hands allegro` or pass --grasps\n")
    assert list((out / "priors").iterdir()) == []


def test_render_index_beyond_the_batch_fails_before_simulating(capsys):
    assert _run(["sim", "--hand", "barrett", "--object", "contactdb+cube_medium",
                 "--grasps", str(FIXTURE_GRASPS), "--render", "5"]) == 2
    err = capsys.readouterr().err
    assert "--render 5" in err and "holds 1 grasps" in err, err


def test_sim_cli_q_outside_limits_names_the_row_and_its_value(tmp_path, capsys):
    from mango_jax import hands
    hand = hands.load_hand("barrett")
    q = np.repeat(np.load(FIXTURE_GRASPS)["q"][:1], 3, axis=0)
    k = int(np.argmax(hand.q_upper[6:] - hand.q_lower[6:])) + 6
    q[2, k] = hand.q_upper[k] + 0.5                 # rows 0 and 1 are inside the limits
    np.savez(tmp_path / "bad.npz", q=q)
    assert _run(["sim", "--hand", "barrett", "--object", "contactdb+cube_medium", "--grasps",
                 str(tmp_path / "bad.npz"), "--backend", "c"]) == 2
    err = capsys.readouterr().err
    assert f"row 2: joint {hand.joint_names[k]!r} (qpos index {k}) = {q[2, k]:.4f} outside" in err, err
    assert "1 of 3 rows" in err and "project_q" in err and "Traceback" not in err


def test_sim_json_into_missing_parents(tmp_path):
    out = tmp_path / "a" / "b" / "r.json"
    assert _run(["sim", "--hand", "barrett", "--object", "contactdb+cube_medium",
                 "--grasps", str(FIXTURE_GRASPS), "--backend", "c", "--json", str(out)]) == 0
    assert len(json.loads(out.read_text())["success"]) == len(np.load(FIXTURE_GRASPS)["q"])


# ---------------------------------------------------------------------------- malformed files

def _bad_npz(tmp_path: Path, kind: str) -> Path:
    p = tmp_path / f"{kind}.npz"
    if kind == "text":
        p.write_text("q = [0, 0, 0]\n")
    elif kind == "npy":
        with open(p, "wb") as f:
            np.save(f, np.zeros((2, 14)))
    else:
        np.savez(p, not_q=np.zeros(3))
    return p


@pytest.mark.parametrize("kind, says", [("text", "not a readable .npz"), ("npy", "single array"),
                                        ("missing", "lacks the array")])
def test_sim_grasps_file_malformed(kind, says, tmp_path, capsys):
    p = _bad_npz(tmp_path, kind)
    assert _run(["sim", "--hand", "barrett", "--object", OBJ, "--grasps", str(p)]) == 2
    err = capsys.readouterr().err
    assert says in err and str(p) in err and "allow_pickle" not in err, err


@pytest.mark.parametrize("kind", ["text", "npy", "missing"])
def test_gaussians_and_dataset_npz_malformed(kind, tmp_path):
    from mango_jax import gaussians
    from mango_jax.dataset import candidates
    p = _bad_npz(tmp_path, kind)
    for load in (gaussians.load_npz, candidates.load_npz):
        with pytest.raises(fileio.BadFileError) as e:
            load(p) if load is gaussians.load_npz else load(p, ("q",))
        assert str(p) in str(e.value) and "allow_pickle" not in str(e.value)
    assert isinstance(e.value, ValueError)   # old `except ValueError` clauses still catch it


@pytest.mark.parametrize("cmd", ["quality", "sheet", "fit"])
def test_gaussians_malformed_fit_names_it(cmd, tmp_path, capsys):
    """A damaged fit file in quality, sheet and a fit's resume check (the file counts as done)."""
    stem = "text"
    p = _bad_npz(tmp_path, stem)
    argv = {"quality": ["quality", "--fits", str(tmp_path)],
            "sheet": ["sheet", "--fits", str(tmp_path), "--png", str(tmp_path / "s.png")],
            "fit": ["fit", str(handgen.box_object(tmp_path / "meshes" / f"{stem}.stl")),
                    "--out", str(tmp_path), "--preset", "cpu"]}[cmd]
    if cmd == "fit":
        for rel in (f"{stem}.ply", f"mesh_fitted/{stem}.npz", f"point_cloud/{stem}.npz"):
            (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
            (tmp_path / rel).write_text("x")
    assert _run(["gaussians", *argv]) == 2
    err = capsys.readouterr().err
    assert str(p) in err and "not a readable .npz" in err and "Traceback" not in err, err


def _nan_obj(path: Path):
    import trimesh
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    box.export(path)
    lines = path.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("v "))
    lines[first] = "v nan 0.0 0.0"
    path.write_text("\n".join(lines) + "\n")


def test_nan_vertex_in_a_hand_mesh(tmp_path, capsys):
    urdf = handgen.three_finger_hand(tmp_path / "hand", mesh_ext="obj")
    _nan_obj(tmp_path / "hand" / "meshes" / "palm.obj")
    assert _run(["hands", "convert", str(urdf), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "palm.obj" in err and "NaN" in err and "Traceback" not in err


def test_nan_vertex_in_an_object_mesh(tmp_path, capsys):
    mesh = tmp_path / "nanbox.obj"
    _nan_obj(mesh)
    assert _run(["objects", "decompose", str(mesh), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "nanbox.obj" in err and "NaN" in err


def test_decompose_unknown_decomposition_names_the_valid_ones(tmp_path, capsys):
    assert _run(["objects", "decompose", OBJ, "--decompositions", "default,finer",
                 "--out", str(tmp_path / "o")]) == 2
    assert "error: unknown decomposition 'finer'; valid: ['default', 'fine']" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()       # nothing started, not even the default one


def test_decompose_all_checks_every_mesh_before_any_coacd_run(tmp_path, monkeypatch, capsys):
    from mango_jax.objects import cli as ocli, decompose
    nan1, nan2 = tmp_path / "nanbox.obj", tmp_path / "nanbox2.obj"
    _nan_obj(nan1)
    _nan_obj(nan2)
    runs = []
    monkeypatch.setattr(decompose, "_run_coacd", lambda mesh, cfg: runs.append(mesh) or [])
    monkeypatch.setattr(ocli.assets, "all_objects", lambda: [OBJ, str(nan1), "ycb+nope", str(nan2)])
    out = tmp_path / "out"
    assert _run(["objects", "decompose", "--all", "--out", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert runs == [] and list(out.iterdir()) == []     # CoACD never started, nothing written
    nan = "has NaN/inf coordinates in 1 of its 8 vertices (the first: vertex 0); fix or re-export the file"
    assert err[0] == "error: 3 of 4 objects cannot be decomposed (nothing was started); fix or leave out:"
    assert err[1] == f"  {nan1}: object mesh {nan1} {nan}"
    assert err[2].startswith("  ycb+nope: unknown object 'ycb+nope'; benchmark objects are listed in")
    assert err[3] == f"  {nan2}: object mesh {nan2} {nan}"
    assert len(err) == 4


# ---------------------------------------------------------------------------- config values

@pytest.mark.parametrize("argv, says", [
    (["pretrain", "train", "--config.batch_size=0"], "batch_size must be > 0"),
    (["pretrain", "train", "--config.steps=-5"], "steps must be > 0"),
    (["train", "--config.epochs=-1"], "epochs must be > 0"),
    (["data", "data", "--config.n_candidates=0"], "n_candidates must be > 0"),
    (["data", "baseline", "--config.n_per_object=0"], "n_per_object must be > 0"),
    (["eval", "run", "--config.n_per_object=0"], "n_per_object must be > 0"),
    (["gaussians", "fit", OBJ, "--config.select.budget=0"], "select.budget must be > 0"),
    (["gaussians", "fit", OBJ, "--config.render.size=big"], "'render.size': cannot read 'big'"),
    (["gaussians", "fit", OBJ, "--config.render=64"], "'render' is a group; set one of its fields"),
])
def test_invalid_config_values_write_nothing(argv, says, tmp_path, capsys):
    out = tmp_path / "out"
    flag = ["--workdir", str(out)] if argv[0] in ("pretrain", "train") else ["--out", str(out)]
    assert _run(argv + flag) == 2
    assert says in capsys.readouterr().err
    assert not out.exists()


def test_pretrain_batch_zero_then_a_valid_rerun_in_the_same_workdir(tmp_path, capsys):
    work = str(tmp_path / "run")
    tiny = ["--config.encoder.k=8", "--config.encoder.widths=16,16,32", "--config.encoder.dim=32",
            "--config.decoder.hidden=64,32", "--config.train_hands=barrett", "--config.steps=2",
            "--config.log_every=1", "--config.ckpt_every=2", "--no-progress"]
    assert _run(["pretrain", "train", "--workdir", work, *tiny, "--config.batch_size=0"]) == 2
    assert _run(["pretrain", "train", "--workdir", work, *tiny, "--config.batch_size=2"]) == 0
    rows = [json.loads(r) for r in open(Path(work) / "metrics.jsonl")]
    assert [r["step"] for r in rows] == [1, 2]


# ---------------------------------------------------------------------------- names

def test_unknown_object_and_hand_named_with_the_fix(tmp_path, capsys):
    out = ["--out", str(tmp_path / "o")]
    assert _run(["data", "data", "--hands", "barrett", "--objects", "ycb+nope", *out]) == 2
    err = capsys.readouterr().err
    assert "unknown object(s) ['ycb+nope']" in err and "all_objects" in err and "'ycb+nope'\n" not in err
    assert _run(["data", "data", "--hands", "barett", *out]) == 2
    err = capsys.readouterr().err
    assert "unknown hand(s) ['barett']; known:" in err and "barrett" in err and "unseen" not in err
    assert _run(["pretrain", "train", "--workdir", str(tmp_path / "w"),
                 "--config.train_hands=barett"]) == 2
    assert "unknown hand(s) ['barett']" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------------------- stops and resumes

def test_stale_temp_files_are_removed_and_ignored(tmp_path):
    from mango_jax.gaussians import cli as gcli
    from mango_jax.gaussians.io import COMMITTED
    name = "contactdb+cube_large.npz"
    (tmp_path / name).write_bytes((COMMITTED / name).read_bytes())
    (tmp_path / f".{name}.k3j_9xq2.npz").write_bytes(b"PK\x03\x04 torn")   # a killed write
    rows = gcli._load_all(tmp_path)
    assert [r["stem"] for r in rows] == ["contactdb+cube_large"]
    assert fileio.remove_stale_temps(tmp_path) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_gaussian_fit_resumed_with_another_config_refuses(tmp_path, capsys):
    from mango_jax.gaussians.io import COMMITTED
    stem = "contactdb+cube_large"
    for rel in (f"{stem}.npz", f"{stem}.ply", f"mesh_fitted/{stem}.npz", f"point_cloud/{stem}.npz"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_bytes((COMMITTED / rel).read_bytes())
    before = (tmp_path / f"{stem}.npz").read_bytes()
    # the committed fits use the cpu preset; resuming this folder with the gpu one must not
    # report them as done
    assert _run(["gaussians", "fit", stem, "--out", str(tmp_path), "--preset", "gpu"]) == 2
    err = capsys.readouterr().err
    assert "different config" in err and "--force" in err
    assert (tmp_path / f"{stem}.npz").read_bytes() == before


def test_metrics_rows_after_the_restored_step_are_dropped(tmp_path):
    from mango_jax.train.runs import truncate_metrics
    p = tmp_path / "metrics.jsonl"
    p.write_text("".join(json.dumps({"step": s, "loss": 1.0 / s}) + "\n" for s in (5, 10, 15))
                 + '{"step": 20, "lo')                       # torn by a kill mid-write
    assert truncate_metrics(p, 10) == 2
    assert [json.loads(r)["step"] for r in p.read_text().splitlines()] == [5, 10]
    assert truncate_metrics(p, 10) == 0


# ---------------------------------------------------------------------------- field-model kill/resume

def _field_cfg():
    import dataclasses
    from test_field_model import TINY
    return dataclasses.replace(TINY, epochs=6 * 2 / 284, log_every=2, ckpt_every=3)  # 6 steps


def _rows(work: Path) -> dict:
    rows = [json.loads(r) for r in open(work / "metrics.jsonl")]
    steps = [r["step"] for r in rows]
    assert len(steps) == len(set(steps)), f"metrics rows repeated: {steps}"
    return {r["step"]: r["l_reg"] for r in rows}


@pytest.fixture(scope="module")
def field_full(tmp_path_factory):
    from mango_jax.train import field as T
    work = tmp_path_factory.mktemp("field") / "full"
    assert T.train(_field_cfg(), work, progress=False)["step"] == 6
    return _rows(work)


def test_field_sigint_saves_and_resumes_losing_nothing(tmp_path, monkeypatch, field_full):
    import signal
    from mango_jax.train import field as T
    step, calls = T.train_step, []

    def interrupted_step(*a, **k):   # Ctrl-C arrives during step 2 (the real signal path)
        calls.append(1)
        if len(calls) == 2:
            signal.raise_signal(signal.SIGINT)
        return step(*a, **k)

    monkeypatch.setattr(T, "train_step", interrupted_step)
    work = tmp_path / "run"
    part = T.train(_field_cfg(), work, progress=False)
    assert part["stopped"] == "interrupt" and part["step"] == 2   # checkpointed at the stop
    monkeypatch.setattr(T, "train_step", step)
    rest = T.train(_field_cfg(), work, progress=False)
    assert rest["resumed_from"] == 2 and rest["step"] == 6
    got = _rows(work)
    assert sorted(got) == sorted(field_full)
    for s in (4, 6):
        assert got[s] == pytest.approx(field_full[s], rel=1e-5)


@pytest.mark.parametrize("damage", ["killed_before_save", "corrupted"])
def test_field_resume_after_a_kill_or_a_damaged_checkpoint(damage, tmp_path, field_full, capsys):
    import shutil
    from mango_jax.train import field as T
    work = tmp_path / "run"
    T.train(_field_cfg(), work, progress=False)          # logs 2, 4, 6; checkpoints 3, 6
    last = work / "checkpoints" / "6"
    assert last.is_dir()
    if damage == "killed_before_save":   # the loop logs step 6, then a kill comes before its save
        shutil.rmtree(last)
    else:                                # a torn write: every file of the newest step garbled
        for f in (p for p in last.rglob("*") if p.is_file()):
            f.write_bytes(b"\x00garbage")
    rest = T.train(_field_cfg(), work, progress=False)
    assert rest["resumed_from"] == 3 and rest["step"] == 6
    if damage == "corrupted":
        assert "checkpoint 6 could not be restored" in capsys.readouterr().err
    got = _rows(work)                     # step 6's row is not repeated
    assert sorted(got) == [2, 4, 6]       # row 4 averages steps 3 and 4, as in the unbroken run
    for s in (2, 4, 6):
        assert got[s] == pytest.approx(field_full[s], rel=1e-5)


def _pretrain_interrupted_at(step: int, monkeypatch):
    """P.make_train_step patched so that Ctrl-C arrives during the given step (the real signal)."""
    import signal
    from mango_jax.train import pretrain as P
    make = P.make_train_step

    def make_interrupted(c):
        fn, calls = make(c), []

        def stepped(*a):
            calls.append(1)
            if len(calls) == step:
                signal.raise_signal(signal.SIGINT)
            return fn(*a)
        return stepped
    monkeypatch.setattr(P, "make_train_step", make_interrupted)
    return make


def _metric_rows(work: Path) -> dict:
    rows = [json.loads(r) for r in open(work / "metrics.jsonl")]
    assert len(rows) == len({r["step"] for r in rows}), rows
    return {r["step"]: (r["loss"], r["top1"]) for r in rows}


@pytest.fixture(scope="module")
def pretrain_full(tmp_path_factory):
    """An unbroken 6-step pretrain run (log every 2 steps, no periodic checkpoint)."""
    from test_pretrain import TINY
    from mango_jax.train import pretrain as P
    cfg = P.apply_overrides(TINY, ["steps=6", "log_every=2", "ckpt_every=100"])
    work = tmp_path_factory.mktemp("pretrain") / "full"
    P.train(cfg, work, progress=False)
    return cfg, work


def test_pretrain_sigint_saves_a_checkpoint_and_resumes(tmp_path, monkeypatch, pretrain_full):
    import jax
    from mango_jax.train import pretrain as P
    cfg, full = pretrain_full
    make = _pretrain_interrupted_at(3, monkeypatch)   # between the rows of steps 2 and 4
    part = P.train(cfg, tmp_path / "a", progress=False)
    assert part["stopped"] == "interrupt" and part["step"] == 3
    assert [json.loads(r)["step"] for r in open(tmp_path / "a" / "metrics.jsonl")] == [2]
    monkeypatch.setattr(P, "make_train_step", make)
    assert P.train(cfg, tmp_path / "a", progress=False)["resumed_from"] == 3
    (_, pa, sa), (_, pb, _) = P.load_checkpoint(tmp_path / "a"), P.load_checkpoint(full)
    assert sa == 6
    for x, y in zip(jax.tree_util.tree_leaves(pa), jax.tree_util.tree_leaves(pb)):
        np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-6)
    # the row of step 4 averages steps 3 (before the stop) and 4 (after it), as the unbroken run's
    got, want = _metric_rows(tmp_path / "a"), _metric_rows(full)
    assert sorted(got) == [2, 4, 6]
    for s in (2, 4, 6):
        np.testing.assert_allclose(got[s], want[s], rtol=1e-5)


def test_pretrain_resume_past_a_corrupted_latest_checkpoint(tmp_path, pretrain_full, capsys):
    """A torn newest checkpoint: reported, moved to checkpoints.damaged/, the previous one
    restores, and the finished run equals the unbroken one (parameters and every metrics row)."""
    import jax
    from mango_jax.train import pretrain as P
    cfg, full = pretrain_full
    work = tmp_path / "a"
    P.train(P.apply_overrides(cfg, ["steps=5", "ckpt_every=3"]), work, progress=False)  # 3, 5
    for f in (p for p in (work / "checkpoints" / "5").rglob("*") if p.is_file()):
        f.write_bytes(b"\x00garbage")
    capsys.readouterr()
    rest = P.train(P.apply_overrides(cfg, ["ckpt_every=3"]), work, progress=False)
    assert rest["resumed_from"] == 3 and rest["step"] == 6
    err = capsys.readouterr().err
    assert "checkpoint 5 could not be restored" in err and "Traceback" not in err
    assert (work / "checkpoints.damaged" / "5").is_dir()
    (_, pa, _), (_, pb, _) = P.load_checkpoint(work), P.load_checkpoint(full)
    for x, y in zip(jax.tree_util.tree_leaves(pa), jax.tree_util.tree_leaves(pb)):
        np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-6)
    got, want = _metric_rows(work), _metric_rows(full)
    assert sorted(got) == [2, 4, 6]
    for s in (2, 4, 6):
        np.testing.assert_allclose(got[s], want[s], rtol=1e-5)


def test_pretrain_resume_without_a_window_record_skips_the_partial_row(tmp_path, monkeypatch,
                                                                      pretrain_full):
    from mango_jax.train import pretrain as P
    from mango_jax.train.runs import MetricsWindow
    cfg, full = pretrain_full
    make = _pretrain_interrupted_at(3, monkeypatch)
    P.train(cfg, tmp_path / "a", progress=False)
    rec = json.loads((tmp_path / "a" / MetricsWindow.FILE).read_text())
    assert list(rec) == ["3"] and rec["3"]["n"] == 1 and rec["3"]["partial"] is False
    (tmp_path / "a" / MetricsWindow.FILE).unlink()    # e.g. a checkpoint of an older version
    monkeypatch.setattr(P, "make_train_step", make)
    P.train(cfg, tmp_path / "a", progress=False)
    got, want = _metric_rows(tmp_path / "a"), _metric_rows(full)
    assert sorted(got) == [2, 6]          # row 4 would average step 4 alone: not written
    np.testing.assert_allclose(got[6], want[6], rtol=1e-5)


@pytest.mark.parametrize("argv", [
    ["sim", "--hand", "barrett", "--object", "ycb+nope", "--grasps", str(FIXTURE_GRASPS)],
    ["sim", "--hand", "barrett", "--object", "nope", "--grasps", str(FIXTURE_GRASPS)],
    ["objects", "decompose", "ycb+nope", "--out", "{tmp}/o"],
])
def test_unknown_object_is_a_message_not_a_quoted_key(argv, tmp_path, capsys):
    assert _run([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    err = capsys.readouterr().err
    assert "error: unknown object" in err or "error: object 'nope'" in err, err
    assert "all_objects" in err and 'error: "' not in err


def test_demo_unknown_hand_fails_before_any_work(tmp_path, capsys):
    assert _run(["demo", "--hands", "barrett,nohand", "-n", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--hand 'nohand': unknown hand 'nohand'" in err and "Traceback" not in err, err
    assert not list((tmp_path / "demo").rglob("grasps.npz"))    # barrett's grasps never started


def test_eval_unknown_hand_fails_before_any_work(tmp_path, capsys):
    assert _run(["eval", "run", "--config.hands=barett", "--out", str(tmp_path / "e")]) == 2
    assert "unknown hand(s) ['barett']; known:" in capsys.readouterr().err
    assert not (tmp_path / "e").exists()
