"""MJX simulation test: compilations per hand x object before and after the padded object shape.

Before (``mango_jax/sim.py`` at commit BASE, loaded from git): the rollout closed over the
scene, so every object compiled its own. After: one compiled rollout per hand serves every
object of the padded shape (``mango_jax.sim.mjx_batch``).

    # labels of fixed grasp batches with the old code (writes results/sim_compile_before.json)
    python experiments/sim_compile_count.py record
    # the same batches with the current code, compared label by label (sim_compile_after.json)
    python experiments/sim_compile_count.py compare
    # the same batches with the wrist moved 1e-7 m: the protocol's own rounding sensitivity,
    # with the current code and with the old one (sim_compile_sensitivity[_before].json)
    python experiments/sim_compile_count.py sensitivity --eps 1e-7
    python experiments/sim_compile_count.py sensitivity --eps 1e-7 --code before
    # run time of a 1-hull object in 8 slots against 1 slot (sim_compile_padcost.json)
    python experiments/sim_compile_count.py padcost
    # compile count and time over the 40 test objects, one hand (sim_compile.json)
    python experiments/sim_compile_count.py count --hand barrett --before-objects 4

``count`` uses B=2 and a short horizon (close_time = push_time = 10 ms, 14 steps): compile
work does not depend on the horizon (the steps are a fori_loop inside a scan), and the
grasps are irrelevant to it. Compilation is counted from JAX's own events
(``/jax/core/compile/backend_compile_duration``: one per XLA compilation), timed as tracing +
lowering + XLA compile.
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "experiments" / "results"
BASE = "944a6f0"        # last commit with the per-object MJX compilation
MACHINE = "2-core CPU (dev machine, shared with other jobs; no GPU)"
FIELDS = ("success", "displacement", "contact_count", "penetration", "diverged")

# (hand, object, how the q batch is made): B=3 everywhere, so that one compilation per hand
# serves every case of the new path (and tests/test_sim.py's batch).
CASES = [
    ("barrett", "contactdb+cube_medium", "fixture"),     # 1 hull: hold, far, buried
    ("barrett", "contactdb+hammer", "committed"),        # 3 hulls
    ("barrett", "ycb+mustard_bottle", "committed"),      # 8 hulls
    ("barrett", "contactdb+pyramid_medium", "committed"),  # 1 hull of 5 vertices (< a box's 8)
    ("allegro", "ycb+banana", "committed"),              # 8 hulls, a second hand
]


def load_before(commit: str = BASE):
    """mango_jax/sim.py as of ``commit``, as module mango_jax._sim_before."""
    src = subprocess.check_output(["git", "show", f"{commit}:mango_jax/sim.py"], cwd=REPO, text=True)
    name = "mango_jax._sim_before"
    mod = types.ModuleType(name)
    mod.__package__ = "mango_jax"
    mod.__file__ = f"<git {commit}:mango_jax/sim.py>"
    sys.modules[name] = mod
    exec(compile(src, mod.__file__, "exec"), mod.__dict__)
    return mod


def git_commit() -> str:
    c = subprocess.check_output(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, text=True).strip()
    dirty = subprocess.run(["git", "diff", "--quiet", "HEAD", "--", "mango_jax/sim"],
                           cwd=REPO).returncode != 0
    untracked = subprocess.check_output(["git", "ls-files", "--others", "--exclude-standard",
                                         "mango_jax/sim"], cwd=REPO, text=True).strip()
    return c + ("+uncommitted mango_jax/sim" if dirty or untracked else "")


def case_batch(hand: str, obj: str, how: str) -> np.ndarray:
    """The fixed q batch [3, Q] of a case."""
    if how == "fixture":      # tests/test_sim.py's batch: the holding grasp, far away, buried
        import mujoco
        from mango_jax import hands
        q = np.load(REPO / "tests" / "fixtures" / "sim_hold_barrett_cube_medium.npz")["q"].astype(np.float32)
        far = q.copy()
        far[:, :3] += np.array([0.5, 0.0, 0.0], np.float32)
        m = hands.load_hand(hand).mj_model
        d = mujoco.MjData(m)
        d.qpos[:] = q[0]
        mujoco.mj_kinematics(m, d)
        buried = q.copy()
        buried[:, :3] -= d.xipos[1].astype(np.float32)
        return np.concatenate([q, far, buried])
    with np.load(REPO / "mango_jax" / "data" / "grasps" / hand / f"{obj}.npz") as z:
        q = z["q"][:3].astype(np.float32)
    q[2, :3] *= 1.15            # one grasp's wrist 15% further from the object centre
    return q


def _labels(r) -> dict:
    return {k: np.asarray(getattr(r, k)).tolist() for k in FIELDS}


def _write(path: Path, rec: dict) -> None:
    path.write_text(json.dumps(rec, indent=1) + "\n")
    print(f"wrote {path.relative_to(REPO)}", flush=True)


def _meta(command: str) -> dict:
    import jax
    import mujoco
    return dict(date=datetime.date.today().isoformat(), commit=git_commit(), machine=MACHINE,
                command=command, jax=jax.__version__, mujoco=mujoco.__version__,
                jax_device=str(jax.devices()[0]))


def cmd_record(a) -> None:
    old = load_before(a.base)
    cases = []
    for hand, obj, how in CASES:
        q = case_batch(hand, obj, how)
        scene = old.make_scene(hand, obj)
        t = time.perf_counter()
        rm = old.evaluate(scene, None, q, backend="mjx")
        t_mjx = time.perf_counter() - t
        rc = old.evaluate(scene, None, q, backend="c", nthread=2)
        cases.append(dict(hand=hand, object=obj, batch=how, n_hulls=scene.n_hulls,
                          q=q.tolist(), mjx=_labels(rm), c=_labels(rc),
                          mjx_seconds_incl_compile=round(t_mjx, 1)))
        print(json.dumps({k: cases[-1][k] for k in ("hand", "object", "n_hulls", "mjx_seconds_incl_compile")}),
              "mjx", rm.success.tolist(), "c", rc.success.tolist(), flush=True)
    rec = _meta("python experiments/sim_compile_count.py record")
    rec.update(code=f"mango_jax/sim.py at {a.base} (per hand x object MJX compilation)",
               protocol="SimConfig() defaults (full protocol, 1400 steps)", cases=cases)
    _write(RESULTS / "sim_compile_before.json", rec)


def compare_case(sim, case: dict, backends=("mjx", "c")) -> dict:
    """Run one recorded case with the current code; per backend, labels and float differences."""
    q = np.asarray(case["q"], np.float32)
    scene = sim.make_scene(case["hand"], case["object"])
    out = {}
    for be in backends:
        r = (sim.evaluate(scene, None, q, backend="mjx") if be == "mjx"
             else sim.evaluate(scene, None, q, backend="c", nthread=2))
        ref = case[be]
        now = _labels(r)
        d_disp = np.abs(np.asarray(now["displacement"]) - np.asarray(ref["displacement"]))
        d_pen = np.abs(np.asarray(now["penetration"]) - np.asarray(ref["penetration"]))
        out[be] = dict(labels_equal=now["success"] == ref["success"] and now["diverged"] == ref["diverged"],
                       contacts_equal=now["contact_count"] == ref["contact_count"],
                       max_abs_displacement_diff_m=float(d_disp.max()),
                       max_abs_penetration_diff_m=float(d_pen.max()), now=now)
    return out


def cmd_compare(a) -> None:
    from mango_jax import sim
    before = json.loads((RESULTS / "sim_compile_before.json").read_text())
    n0 = sim.mjx_compile_count()
    rows = []
    for case in before["cases"]:
        t = time.perf_counter()
        res = compare_case(sim, case)
        rows.append(dict(hand=case["hand"], object=case["object"], n_hulls=case["n_hulls"],
                         seconds=round(time.perf_counter() - t, 1), **res))
        print(json.dumps({k: rows[-1][k] for k in ("hand", "object", "seconds")}),
              {be: {k: v for k, v in res[be].items() if k != "now"} for be in res}, flush=True)
    rec = _meta("python experiments/sim_compile_count.py compare")
    rec.update(before=f"results/sim_compile_before.json (code at {before['commit']})",
               mjx_compilations=sim.mjx_compile_count() - n0, cases=rows)
    _write(RESULTS / "sim_compile_after.json", rec)


def cmd_sensitivity(a) -> None:
    """How far the protocol's own rounding noise moves the numbers: the current MJX path on each
    recorded batch and on it with the wrist moved by ``--eps`` m (a few float32 ulps), side by
    side; compared with the before/after differences of sim_compile_after.json."""
    if a.code == "before":
        sim = load_before(a.base)
    else:
        from mango_jax import sim
    before = json.loads((RESULTS / "sim_compile_before.json").read_text())
    after = json.loads((RESULTS / "sim_compile_after.json").read_text())
    rows = []
    for case, aft in zip(before["cases"], after["cases"]):
        if (a.hand and case["hand"] != a.hand) or (a.objects and case["object"] not in a.objects.split(",")):
            continue
        q = np.asarray(case["q"], np.float32)
        qe = q.copy()
        qe[:, 0] += np.float32(a.eps)
        assert np.all(qe[:, 0] != q[:, 0])
        scene = sim.make_scene(case["hand"], case["object"])
        r = sim.evaluate(scene, None, np.concatenate([q, qe]), backend="mjx")
        n = len(q)
        d0, d1 = r.displacement[:n].astype(float), r.displacement[n:].astype(float)
        old, new = np.asarray(case["mjx"]["displacement"]), np.asarray(aft["mjx"]["now"]["displacement"])
        rows.append(dict(hand=case["hand"], object=case["object"],
                         displacement_q=d0.tolist(), displacement_q_eps=d1.tolist(),
                         success_q=r.success[:n].tolist(), success_q_eps=r.success[n:].tolist(),
                         contact_count_q=r.contact_count[:n].tolist(),
                         contact_count_q_eps=r.contact_count[n:].tolist(),
                         max_abs_eps_effect_m=float(np.abs(d1 - d0).max()),
                         max_abs_before_after_m=float(np.abs(new - old).max()),
                         same_as_recorded_batch_of_3=bool(np.allclose(
                             d0, old if a.code == "before" else new, rtol=0, atol=1e-6))))
        print(json.dumps({k: v for k, v in rows[-1].items() if "max" in k or k in ("object", "success_q", "success_q_eps")}),
              flush=True)
    rec = _meta("python experiments/sim_compile_count.py " + " ".join(sys.argv[1:]))
    rec.update(code=(f"mango_jax/sim.py at {a.base}" if a.code == "before" else "current"),
               eps_m=a.eps, perturbation="wrist x translation + eps on every grasp (float32)",
               note="batch = the recorded 3 grasps and the 3 perturbed ones (B=6)", cases=rows)
    _write(RESULTS / f"sim_compile_sensitivity{'_before' if a.code == 'before' else ''}.json", rec)


def cmd_padcost(a) -> None:
    """Run time of one rollout batch (after compilation) in the default 8-slot shape and in a
    shape of the object's own hull count: what padding costs a 1-hull object."""
    from mango_jax import sim
    from mango_jax.sim import padding
    before = json.loads((RESULTS / "sim_compile_before.json").read_text())
    rows = []
    for case in before["cases"]:
        if case["object"] not in a.objects.split(","):
            continue
        q = np.asarray(case["q"], np.float32)
        for pad in (padding.DEFAULT_PAD, padding.HullPad(n_hulls=case["n_hulls"])):
            scene = sim.make_scene(case["hand"], case["object"], pad=pad)
            t = time.perf_counter()
            sim.evaluate(scene, None, q, backend="mjx")
            t_first = time.perf_counter() - t
            t = time.perf_counter()
            r = sim.evaluate(scene, None, q, backend="mjx")
            t_run = time.perf_counter() - t
            rows.append(dict(hand=case["hand"], object=case["object"], n_hulls=case["n_hulls"],
                             hull_slots=pad.n_hulls, batch=len(q), first_call_seconds=round(t_first, 1),
                             run_seconds=round(t_run, 1), success=r.success.tolist()))
            print(json.dumps(rows[-1]), flush=True)
    rec = _meta("python experiments/sim_compile_count.py " + " ".join(sys.argv[1:]))
    rec.update(protocol="SimConfig() defaults (1400 steps)", cases=rows)
    _write(RESULTS / "sim_compile_padcost.json", rec)


class CompileMonitor:
    """Counts XLA compilations and sums trace + lowering + compile seconds (JAX events)."""
    EVENTS = {"/jax/core/compile/jaxpr_trace_duration": "trace",
              "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower",
              "/jax/core/compile/backend_compile_duration": "compile"}

    def __init__(self):
        import jax
        self.reset()
        jax.monitoring.register_event_duration_secs_listener(self._on)

    def reset(self):
        self.n = 0
        self.seconds = dict(trace=0.0, lower=0.0, compile=0.0)
        self.big = []              # durations of XLA compilations over 1 s (the rollouts)

    def _on(self, event, duration, **kw):
        k = self.EVENTS.get(event)
        if k is None:
            return
        self.seconds[k] += duration
        if k == "compile":
            self.n += 1
            if duration > 1.0:
                self.big.append(round(duration, 1))

    def snapshot(self) -> dict:
        return dict(xla_compilations=self.n, rollout_compilations=len(self.big),
                    seconds={k: round(v, 1) for k, v in self.seconds.items()},
                    total_seconds=round(sum(self.seconds.values()), 1))


def _count_path(mod, hand, objs, cfg, mon, label) -> dict:
    h = None
    per = []
    t_all = time.perf_counter()
    mon.reset()
    for name in objs:
        before = mon.snapshot()
        t = time.perf_counter()
        scene = mod.make_scene(hand, name, cfg)
        h = scene.hand
        q = np.zeros((2, h.nq), np.float32)
        q[:, 6:] = 0.5 * (h.q_lower[6:] + h.q_upper[6:])
        q[:, 0] = [0.3, 0.35]
        r = mod.evaluate(scene, None, q, backend="mjx")
        after = mon.snapshot()
        per.append(dict(object=name, n_hulls=scene.n_hulls, seconds=round(time.perf_counter() - t, 1),
                        rollout_compilations=after["rollout_compilations"] - before["rollout_compilations"],
                        compile_seconds=round(after["total_seconds"] - before["total_seconds"], 1),
                        finite=bool(np.isfinite(r.displacement).all())))
        print(label, json.dumps(per[-1]), flush=True)
    tot = mon.snapshot()
    tot.update(objects=len(objs), wall_seconds=round(time.perf_counter() - t_all, 1), per_object=per)
    return tot


def cmd_count(a) -> None:
    import jax  # noqa: F401
    from mango_jax import assets, objects
    from mango_jax import sim
    objs = assets.split_objects("cmap.test") + assets.split_objects("ycb_novel.test")
    assert len(objs) == 40, len(objs)
    short = dict(close_time=0.01, push_time=0.01)
    mon = CompileMonitor()
    rec = _meta("python experiments/sim_compile_count.py " + " ".join(sys.argv[1:]))
    rec.update(hand=a.hand, batch=2, horizon="close_time = push_time = 0.01 s (14 steps of 5 ms)",
               objects="cmap.test + ycb_novel.test (40)")
    after = _count_path(sim, a.hand, objs[:a.after_objects], dataclasses.replace(sim.SimConfig(), **short),
                        mon, "after")
    after["compile_cache_entries"] = sim.mjx_compile_count()
    rec["after"] = after
    if a.before_objects:
        old = load_before(a.base)
        before = _count_path(old, a.hand, objs[:a.before_objects],
                             dataclasses.replace(old.SimConfig(), **short), mon, "before")
        n = before["objects"]
        per = before["per_object"]
        hulls_40 = np.array([len(objects.convex_decomposition(objects.load_object(o))) for o in objs])
        h, t = np.array([p["n_hulls"] for p in per]), np.array([p["compile_seconds"] for p in per])
        est = None
        if len(set(h.tolist())) > 1:     # compile seconds linear in the hull count, fitted
            k, c0 = np.polyfit(h, t, 1)
            est = round(float(np.sum(c0 + k * hulls_40)), 1)
        before["extrapolated_to_40"] = dict(
            note=f"EXTRAPOLATED from the first {n} of the 40 objects (one compilation per object "
                 "by construction: each scene jits its own closure). scaled: mean x 40; "
                 "by_hulls: compile seconds fitted linear in the hull count over the measured "
                 "objects, summed over the 40 objects' hull counts",
            hull_counts_of_the_40=sorted(hulls_40.tolist()),
            rollout_compilations=40,
            compile_seconds_scaled=round(before["total_seconds"] * 40 / n, 1),
            compile_seconds_by_hulls=est,
            wall_seconds_scaled=round(before["wall_seconds"] * 40 / n, 1))
        rec["before"] = before
    _write(RESULTS / a.out, rec)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--base", default=BASE, help="commit of the old sim.py")
    sub = p.add_subparsers(dest="cmd", required=True)
    sub.add_parser("record")
    sub.add_parser("compare")
    e = sub.add_parser("sensitivity")
    e.add_argument("--eps", type=float, default=1e-7)
    e.add_argument("--hand", default="barrett", help="only this hand's cases ('' for all)")
    e.add_argument("--objects", default="", help="only these objects (comma-separated)")
    e.add_argument("--code", default="after", choices=["after", "before"],
                   help="the current sim.py, or the one at --base")
    pc = sub.add_parser("padcost")
    pc.add_argument("--objects", default="contactdb+cube_medium")
    c = sub.add_parser("count")
    c.add_argument("--hand", default="barrett")
    c.add_argument("--before-objects", type=int, default=4)
    c.add_argument("--after-objects", type=int, default=40)
    c.add_argument("--out", default="sim_compile.json")
    a = p.parse_args()
    {"record": cmd_record, "compare": cmd_compare, "sensitivity": cmd_sensitivity,
     "padcost": cmd_padcost, "count": cmd_count}[a.cmd](a)
    return 0


if __name__ == "__main__":
    sys.exit(main())
