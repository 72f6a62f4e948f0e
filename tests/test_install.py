"""An installed, non-editable build: the wheel's package data loads, and the demo writes only under
its output root (nothing in the repository, the install directory or the working directory)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
HAND = "barrett"

CHECK = """
import sys
from pathlib import Path
import mango_jax as mj
from mango_jax import assets, objects
site = Path(sys.argv[1]).resolve()
assert Path(mj.__file__).resolve().is_relative_to(site), mj.__file__
assert assets.PACKAGE_DATA.resolve().is_relative_to(site), assets.PACKAGE_DATA
assert len(assets.split_objects("cmap.test")) == 10
cfg, params = mj.pretrain.load_release(assets.package_data("robot_encoder.msgpack"))
assert cfg.encoder.dim == 512 and params["encoder"]
assert len(mj.graspdata.load_grasps(sys.argv[2])["q"]) > 1000
assert mj.load_primitives("ycb+banana").mu.shape == (256, 3)
# two decompositions (the nominal 8 hulls, the robust variant's 16), each of all 87 objects
keys = [p.stem.rsplit("_", 1)[1] for p in objects.cache_dirs()[0].glob("*.npz")]
assert sorted(keys.count(k) for k in set(keys)) == [87, 87], sorted(set(keys))
print("package data ok")
"""


def _tree(root: Path) -> dict[str, tuple[int, int]]:
    """relative path -> (size, mtime_ns) of every file under root (git's and pytest's own
    folders and bytecode caches left out)."""
    out = {}
    for dirpath, dirnames, files in os.walk(root):
        dirnames[:] = [d for d in dirnames if d not in (".git", ".pytest_cache", "__pycache__")]
        for f in files:
            p = Path(dirpath) / f
            st = p.stat()
            out[str(p.relative_to(root))] = (st.st_size, st.st_mtime_ns)
    return out


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(site dir, env) of the project built as a wheel from a copy of its sources and installed
    with ``pip install --target`` (no editable hook)."""
    tmp = tmp_path_factory.mktemp("install")
    src = tmp / "src"
    src.mkdir()
    for f in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / f, src / f)
    shutil.copytree(REPO / "mango_jax", src / "mango_jax",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    pip = [sys.executable, "-m", "pip", "-q", "--disable-pip-version-check"]
    subprocess.run(pip + ["wheel", "--no-deps", "-w", str(tmp / "wheel"), str(src)], check=True,
                   timeout=300)
    wheel = next((tmp / "wheel").glob("mango_jax-*.whl"))
    site = tmp / "site"
    subprocess.run(pip + ["install", "--no-deps", "--no-compile", "--target", str(site), str(wheel)],
                   check=True, timeout=300)
    hands = tmp / "hands"            # one converted hand keeps the demo small
    shutil.copytree(REPO / "hands_mjcf" / HAND, hands / HAND)
    env = dict(os.environ, PYTHONPATH=str(site), MANGO_HANDS=str(hands), PYTHONDONTWRITEBYTECODE="1",
               MPLCONFIGDIR=str(tmp / "mpl"), JAX_PLATFORMS="cpu")
    from mango_jax import assets
    env["MANGO_ASSETS"] = str(assets.asset_root().resolve())
    return site, env


def test_installed_package_data_loads(installed, tmp_path):
    site, env = installed
    r = subprocess.run([sys.executable, "-c", CHECK, str(site), HAND], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "package data ok" in r.stdout


def test_installed_demo_writes_only_under_its_output_root(installed, tmp_path):
    site, env = installed
    cwd, out = tmp_path / "cwd", tmp_path / "out"
    cwd.mkdir()
    repo_before, site_before = _tree(REPO), _tree(site)
    r = subprocess.run([sys.executable, "-m", "mango_jax", "demo", "keypoints", "--object", "contactdb+cube_small",
                        "--out", str(out)], cwd=cwd, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert [p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()] == ["demo/keypoints.png"]
    assert not any(cwd.iterdir())
    assert _tree(site) == site_before
    changed = {k for k, v in _tree(REPO).items() if repo_before.get(k) != v}
    assert not changed, sorted(changed)[:10]


# Eight independent batched Cholesky factorisations (B x n x n) per step of a jitted loop, the
# kind of program MJX's rollout is (its Newton step and mass matrix), run 50 times with XLA's
# pool of two; it prints a line after every call.
_LAPACK = """
import sys, jax, jax.numpy as jnp, numpy as np
B, n = int(sys.argv[1]), int(sys.argv[2])
def body(i, c):
    return tuple(y + 1e-6 * jnp.linalg.cholesky(y) for y in c)
r = np.random.default_rng(0).normal(size=(B, n, n)).astype(np.float32)
a = jnp.asarray(r @ r.transpose(0, 2, 1) + n * np.eye(n, dtype=np.float32))
f = jax.jit(lambda a: jax.lax.fori_loop(0, 20, body, tuple(a * (j + 1) for j in range(8))))
for _ in range(50):
    np.asarray(f(a)[0])
    print("call", flush=True)
"""


def _lapack_calls(B, n, timeout) -> tuple[int, bool]:
    """(calls finished, whether the program ended) with XLA's CPU pool of two, within timeout s."""
    env = dict(os.environ, JAX_PLATFORMS="cpu", NPROC="2")
    try:
        r = subprocess.run([sys.executable, "-c", _LAPACK, str(B), str(n)], env=env,
                           capture_output=True, text=True, timeout=timeout)
        assert r.returncode == 0, r.stderr[-2000:]
        return r.stdout.count("call"), True
    except subprocess.TimeoutExpired as e:
        out = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
        return out.count("call"), False


def test_mjx_cpu_chunk_keeps_lapack_from_splitting(monkeypatch):
    """The MJX path's chunk on this CPU, for the real hands' scenes, keeps the batched Cholesky
    under jaxlib's split line: the program above at shadowhand's nv and cap runs its 50 calls
    (3-4 s here), while a batch of 64 hangs on a jaxlib that splits (10 of 10 runs on the 2-core
    dev machine, after a call or two; in CI, sharing the cores, once after 7) and runs through on
    one that does not."""
    from mango_jax import sim
    from mango_jax.sim import mjx_batch
    cfg = sim.SimConfig(chunk=1024)
    splits = mjx_batch.lapack_splits("cpu")
    seen = {}

    def record(B, chunk, arrays, call):           # the chunk sim.evaluate runs at, not the rollout
        seen["chunk"] = chunk
        raise StopIteration

    monkeypatch.setattr(mjx_batch, "_chunks", record)
    nvs, chunks = {}, {}
    for h in ("barrett", "allegro", "shadowhand", "sharpawave"):
        sc = sim.make_scene(h, "contactdb+cube_medium", cfg)
        nvs[h] = sc.mj_model.nv
        q = np.repeat(0.5 * (np.asarray(sc.hand.q_lower) + np.asarray(sc.hand.q_upper))[None], 128, 0)
        with pytest.raises(StopIteration):
            sim.evaluate(sc, None, q, backend="mjx")
        chunks[h] = seen["chunk"]
    if not splits:
        assert chunks == {h: 128 for h in nvs}
    for h, nv in nvs.items():
        if splits:
            assert chunks[h] * (nv ** 3 // 3) < mjx_batch.LAPACK_MIN_WORK <= (chunks[h] + 1) * (nv ** 3 // 3), h
    nv = nvs["shadowhand"]                            # the largest nv: the smallest cap (12)
    if splits:
        assert _lapack_calls(chunks["shadowhand"], nv, 300) == (50, True)
    calls, ended = _lapack_calls(64, nv, 30)
    # hung: short of its 50 calls when the timeout came (how many it does first varies with load)
    assert (calls, ended) == (50, True) if not splits else (calls < 50 and not ended), (calls, ended)


@pytest.mark.parametrize("env, want", [
    ({}, "--xla_cpu_multi_thread_eigen=false"),
    ({"XLA_FLAGS": "--xla_force_host_platform_device_count=2"},
     "--xla_force_host_platform_device_count=2 --xla_cpu_multi_thread_eigen=false"),
    ({"XLA_FLAGS": "--xla_cpu_multi_thread_eigen=true"}, None),     # the user's own choice stays
    ({"MANGO_JAX_EIGEN_THREADS": "1"}, None),                       # opted out
])
def test_cpu_eigen_guard_adds_its_flag_only_where_asked(env, want):
    import mango_jax
    assert mango_jax._xla_flags(env) == want


def test_cpu_eigen_guard_is_accepted_by_the_installed_xla_and_keeps_other_flags():
    """Importing the package sets the flag before JAX starts; this jaxlib accepts it (an unknown
    flag aborts the process) and the user's flags still act (two host devices)."""
    code = ("import os, mango_jax, jax; print(jax.device_count(), float(jax.numpy.ones(3).sum())); "
            "print(os.environ['XLA_FLAGS'])")
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2", JAX_PLATFORMS="cpu")
    env.pop("MANGO_JAX_EIGEN_THREADS", None)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.split("\n")
    assert lines[0] == "2 3.0"
    assert lines[1] == "--xla_force_host_platform_device_count=2 --xla_cpu_multi_thread_eigen=false"
