"""Field-model training over several processes (``train --distributed``, jax.distributed): two CPU
processes of one device each train as one process with two devices does (issue 23 item 1), and
a stopped two-process run resumes from its shared checkpoint."""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
from test_kill_resume import FIELD

ROOT = Path(__file__).resolve().parent.parent
# the tiny field model of test_kill_resume, 6 steps of batch 2 (one row per step)
ARGS = [a for a in FIELD if not a.startswith(("--config.epochs", "--config.log_every", "--config.eval_every"))] \
    + ["--config.epochs=0.042", "--config.log_every=1", "--config.eval_every=6"]   # 6 steps, 284 grasps


def _env(devices: int) -> dict:
    return dict(os.environ, JAX_PLATFORMS="cpu", PYTHONUNBUFFERED="1",
                XLA_FLAGS=f"--xla_force_host_platform_device_count={devices}")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def _two_processes(work: Path, *extra: str) -> list[dict]:
    port = _free_port()
    procs = [subprocess.Popen([sys.executable, "-m", "mango_jax", *ARGS, "--workdir", str(work), *extra,
                               "--distributed", "--coordinator", f"localhost:{port}",
                               "--num-processes", "2", "--process-id", str(i)],
                              cwd=ROOT, env=_env(1), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for i in range(2)]
    outs = [p.communicate(timeout=900) for p in procs]
    for p, (out, err) in zip(procs, outs):
        assert p.returncode == 0, err[-3000:]
    return [json.loads(out.strip().splitlines()[-1]) for out, _ in outs]


def _rows(work: Path) -> list[dict]:
    return [json.loads(line) for line in (work / "metrics.jsonl").read_text().splitlines()]


def test_two_processes_train_as_two_devices_and_resume(tmp_path):
    one = tmp_path / "one"
    r = subprocess.run([sys.executable, "-m", "mango_jax", *ARGS, "--workdir", str(one)], cwd=ROOT,
                       env=_env(2), capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "devices 2" in r.stdout
    two = tmp_path / "two"
    first = _two_processes(two, "--config.time_limit_s=1e-3")    # stops after its first step
    assert [s["stopped"] for s in first] == ["time_limit"] * 2 and first[0]["step"] == first[1]["step"] == 1
    done = _two_processes(two)
    assert [s["resumed_from"] for s in done] == [1, 1] and [s["step"] for s in done] == [6, 6]
    want, got = _rows(one), _rows(two)
    assert [x["step"] for x in got] == [x["step"] for x in want] == [1, 2, 3, 4, 5, 6]
    for a, b in zip(got, want):
        for k in ("loss", "l_reg", "kl"):
            np.testing.assert_allclose(a[k], b[k], rtol=1e-4, err_msg=f"step {a['step']} {k}")
    np.testing.assert_allclose(got[-1]["val"]["all"]["l_reg"], want[-1]["val"]["all"]["l_reg"], rtol=1e-4)
    assert sorted(p.name for p in (two / "checkpoints").iterdir() if p.name.isdigit()) == ["3", "6"]
