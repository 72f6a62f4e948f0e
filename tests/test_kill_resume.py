"""Kill and resume the training CLIs for real (issue 22): ``python -m mango_jax pretrain train``
runs in a subprocess, gets SIGKILL, then SIGINT once a checkpoint exists, and is rerun; the
resumed run must end with the parameters and the metrics rows of an unbroken run.

SLOW-ISH: four CLI runs, 1.5-3 min on a shared 2-core CPU (a shared JAX compilation cache makes all
but the first skip compiling). The field-model trainer's version needs minutes on a CPU (a
cold compile of ~60 s, ~0.5 s a step), so it runs only with MANGO_SLOW_TESTS=1; its resume is
covered in-process by tests/test_hardening.py.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent

PRETRAIN = ["pretrain", "train", "--config.encoder.k=8", "--config.encoder.widths=16,16,32",
            "--config.encoder.dim=32", "--config.decoder.hidden=64,32", "--config.train_hands=barrett",
            "--config.batch_size=2", "--config.lr=1e-3", "--config.steps=60", "--config.log_every=4",
            "--config.ckpt_every=10", "--no-progress"]      # checkpoints fall between log rows
P_STEPS, P_CKPT, P_LOG = 60, 10, 4


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    cache = tmp_path_factory.mktemp("jax_cache")
    return dict(os.environ, JAX_PLATFORMS="cpu", JAX_COMPILATION_CACHE_DIR=str(cache),
                JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0",
                PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))


def _start(argv: list[str], work: Path, env: dict, tag: str) -> subprocess.Popen:
    work.parent.mkdir(parents=True, exist_ok=True)
    with open(work.parent / f"{tag}.out", "w") as out, open(work.parent / f"{tag}.err", "w") as err:
        return subprocess.Popen([sys.executable, "-m", "mango_jax", *argv, "--workdir", str(work)],
                                cwd=REPO, env=env, stdout=out, stderr=err)


def _wait(p: subprocess.Popen, work: Path, tag: str) -> tuple[int, dict | None, str]:
    """(return code, the printed summary or None, stderr) of a finished run."""
    rc = p.wait(timeout=300)
    out = (work.parent / f"{tag}.out").read_text().strip().splitlines()
    err = (work.parent / f"{tag}.err").read_text()
    summary = json.loads(out[-1]) if rc == 0 and out else None
    return rc, summary, err


def _run(argv, work, env, tag) -> dict:
    rc, summary, err = _wait(_start(argv, work, env, tag), work, tag)
    assert rc == 0, err[-3000:]
    return summary


def _signal_after_first_checkpoint(p: subprocess.Popen, work: Path, first: int, sig) -> None:
    ckpt = work / "checkpoints" / str(first)
    t0 = time.monotonic()
    while not ckpt.is_dir():
        if p.poll() is not None:
            pytest.fail(f"the run ended (rc {p.returncode}) before checkpoint {first} was seen")
        assert time.monotonic() - t0 < 300, "no checkpoint after 300 s"
        time.sleep(0.01)
    p.send_signal(sig)


def _steps_on_disk(work: Path) -> list[int]:
    return sorted(int(d.name) for d in (work / "checkpoints").iterdir() if d.name.isdigit())


def _rows(work: Path) -> list[dict]:
    return [json.loads(r) for r in (work / "metrics.jsonl").read_text().splitlines()]


def _numbers(row: dict, prefix: str = "") -> dict:
    """The row's numbers by key path, the timing ones left out."""
    out = {}
    for k, v in row.items():
        if isinstance(v, dict):
            out.update(_numbers(v, f"{prefix}{k}."))
        elif k != "steps_per_s":
            out[prefix + k] = v
    return out


def _same_rows(got: list[dict], want: list[dict]) -> None:
    assert [r["step"] for r in got] == [r["step"] for r in want]      # none lost, none repeated
    for g, w in zip(got, want):
        g, w = _numbers(g), _numbers(w)
        assert sorted(g) == sorted(w), g["step"]
        np.testing.assert_allclose([g[k] for k in sorted(g)], [w[k] for k in sorted(w)], rtol=1e-5,
                                   err_msg=f"row of step {g['step']}")


def _same_final_state(a: Path, b: Path, step: int) -> None:
    """The checkpoints of ``step`` in two run folders hold the same state (parameters and Adam
    moments), read as raw arrays (no model built here)."""
    import jax
    import orbax.checkpoint as ocp
    ta, tb = (ocp.StandardCheckpointer().restore((w / "checkpoints" / str(step) / "default").resolve())
              for w in (a, b))
    assert int(ta["step"]) == int(tb["step"]) == step
    la, lb = jax.tree_util.tree_leaves(ta), jax.tree_util.tree_leaves(tb)
    assert len(la) == len(lb) > 50
    for x, y in zip(la, lb):
        np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-7)


@pytest.fixture(scope="module")
def pretrain_full(tmp_path_factory, env) -> Path:
    work = tmp_path_factory.mktemp("pretrain") / "full"
    s = _run(PRETRAIN, work, env, "full")
    assert s["step"] == P_STEPS and s["resumed_from"] is None and s["stopped"] is None
    assert [r["step"] for r in _rows(work)] == list(range(P_LOG, P_STEPS + 1, P_LOG))
    return work


def test_pretrain_sigkill_then_sigint_then_rerun_loses_nothing(tmp_path, env, pretrain_full):
    """One run folder, three runs: SIGKILL after checkpoint 10; the rerun resumes at the last
    checkpoint and gets Ctrl-C (SIGINT) after its next one; the third run finishes."""
    work = tmp_path / "run"
    p = _start(PRETRAIN, work, env, "killed")
    _signal_after_first_checkpoint(p, work, P_CKPT, signal.SIGKILL)
    assert p.wait(timeout=60) == -signal.SIGKILL
    last = _steps_on_disk(work)[-1]
    assert last % P_CKPT == 0 and P_CKPT <= last < P_STEPS - P_CKPT

    p = _start(PRETRAIN, work, env, "stopped")
    _signal_after_first_checkpoint(p, work, last + P_CKPT, signal.SIGINT)
    rc, s, err = _wait(p, work, "stopped")
    assert rc == 0, err[-3000:]
    assert f"resumed at step {last} -> {P_STEPS}" in (tmp_path / "stopped.out").read_text()
    stop = s["step"]
    assert s["resumed_from"] == last and s["stopped"] == "interrupt"
    assert last + P_CKPT < stop < P_STEPS
    assert "interrupt: saving a checkpoint" in err and "Traceback" not in err
    assert _steps_on_disk(work)[-1] == stop                 # saved at the interruption step
    # the rows the kill left after checkpoint `last` were dropped, not repeated
    assert [r["step"] for r in _rows(work)] == list(range(P_LOG, stop + 1, P_LOG))

    s = _run(PRETRAIN, work, env, "finished")
    assert s["resumed_from"] == stop and s["step"] == P_STEPS and s["stopped"] is None
    # every row equals the unbroken run's, those spanning a stop (steps 9-12 and the one
    # around `stop`) included; so do the parameters and Adam moments
    _same_rows(_rows(work), _rows(pretrain_full))
    _same_final_state(work, pretrain_full, P_STEPS)


# ------------------------------------------------------------------ field model (MANGO_SLOW_TESTS)

FIELD = ["train", "--config.net.d=16", "--config.net.heads=2", "--config.net.knn=4",
         "--config.net.local_blocks=1", "--config.net.global_blocks=1", "--config.net.cross_blocks=1",
         "--config.net.dz=8", "--config.net.pair_hidden=16,8", "--config.batch_size=2",
         "--config.lr=1e-3", "--config.warmup_steps=0", "--config.epochs=0.0845",   # 12 steps
         "--config.train_hands=barrett", "--config.data.grasps=nominal",   # 284 train grasps
         "--config.train_objects=contactdb+alarm_clock,contactdb+hammer", "--config.log_every=4",
         "--config.eval_every=1000", "--config.val_max=2", "--config.ckpt_every=3", "--no-progress"]
F_STEPS, F_CKPT, F_LOG = 12, 3, 4


@pytest.mark.skipif(not os.environ.get("MANGO_SLOW_TESTS"),
                    reason="three field-model CLI runs take 3-6 min on a 2-core CPU; set MANGO_SLOW_TESTS=1")
def test_field_sigkill_then_rerun_resumes_losing_nothing(tmp_path, env):
    full = tmp_path / "full"
    assert _run(FIELD, full, env, "full")["step"] == F_STEPS
    work = tmp_path / "run"
    p = _start(FIELD, work, env, "killed")
    _signal_after_first_checkpoint(p, work, F_CKPT, signal.SIGKILL)
    assert p.wait(timeout=60) == -signal.SIGKILL
    last = _steps_on_disk(work)[-1]
    assert last % F_CKPT == 0 and F_CKPT <= last < F_STEPS
    s = _run(FIELD, work, env, "resumed")
    assert s["resumed_from"] == last and s["step"] == F_STEPS
    want = _rows(full)
    assert [r["step"] for r in want] == [4, 8, 12] and "val" in want[-1]
    _same_rows(_rows(work), want)           # the last row's validation checks the final params
