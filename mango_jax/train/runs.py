"""Run directories shared by the training stages: orbax checkpoints, resumability, fallback."""
from __future__ import annotations

import json
import signal
import sys
from pathlib import Path

from mango_jax.config import config_to_dict


def checkpoint_manager(workdir: Path, keep: int):
    """Synchronous orbax manager for ``<workdir>/checkpoints`` (a state's buffers are donated to
    the next step right after saving, so saves must not run in the background)."""
    import orbax.checkpoint as ocp
    options = ocp.CheckpointManagerOptions(max_to_keep=keep, create=True,
                                           enable_async_checkpointing=False)
    return ocp.CheckpointManager((Path(workdir) / "checkpoints").resolve(), options=options)


def check_resumable(workdir: Path, cfg, resumable: set[str], legacy=None) -> None:
    """Raise ValueError if ``workdir`` holds a run whose config differs from ``cfg`` outside the
    ``resumable`` fields. ``legacy`` (dict -> dict) fills keys whose default changed since."""
    path = Path(workdir) / "config.json"
    if not path.is_file():
        return
    saved = json.loads(path.read_text())
    saved = legacy(saved) if legacy else saved
    # a key added to the config since that run was started reads as its default there
    old = _with_defaults(saved, json.loads(json.dumps(config_to_dict(type(cfg)()))))
    new = json.loads(json.dumps(config_to_dict(cfg)))
    diff = sorted(k for k in set(old) | set(new) if k not in resumable and old.get(k) != new.get(k))
    if diff:
        raise ValueError(f"{workdir} holds a run with a different config (differs in {diff}); "
                         "resume with the same settings or pass a new --workdir")


def _with_defaults(saved: dict, defaults: dict) -> dict:
    """``saved`` with the keys it lacks taken from ``defaults`` (nested dicts merged)."""
    out = dict(defaults)
    for k, v in saved.items():
        out[k] = _with_defaults(v, defaults[k]) if isinstance(v, dict) and isinstance(defaults.get(k), dict) else v
    return out


def restore_latest(mngr, target):
    """The newest checkpoint that restores into ``target``'s structure; a damaged one is skipped
    with a message. Raises ValueError when none restores."""
    import shutil

    import orbax.checkpoint as ocp
    damaged = []
    for step in sorted(mngr.all_steps(), reverse=True):
        try:
            state = mngr.restore(step, args=ocp.args.StandardRestore(target))
        except Exception as e:  # noqa: BLE001 - orbax raises many types for a damaged step
            print(f"checkpoint {step} could not be restored ({type(e).__name__}: {e}); "
                  "trying an older one", file=sys.stderr)
            damaged.append(step)
            continue
        # a damaged step left in place would block the resumed run's save of that step
        # (StepAlreadyExistsError): move it aside, kept for inspection
        ckpt = Path(mngr.directory)
        for d in damaged:
            aside = ckpt.parent / "checkpoints.damaged" / str(d)
            shutil.rmtree(aside, ignore_errors=True)
            aside.parent.mkdir(parents=True, exist_ok=True)
            shutil.move(str(ckpt / str(d)), aside)
            print(f"moved damaged checkpoint {d} to {aside}", file=sys.stderr)
        if damaged:
            mngr.reload()
        return state
    raise ValueError(f"no checkpoint under {mngr.directory} could be restored; remove it to start over")


def init_distributed(coordinator: str | None, num_processes: int | None, process_id: int | None) -> None:
    """Join a multi-process run (``jax.distributed``; e.g. one process per host, each with its
    GPUs) before anything touches a device. No arguments: the cluster's environment (SLURM, ...)
    names them. On CPU hosts the collectives go through gloo."""
    import os

    import jax
    if os.environ.get("JAX_PLATFORMS", "").startswith("cpu"):
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(coordinator_address=coordinator, num_processes=num_processes,
                               process_id=process_id)
    # The first collective sets up the processes' communicator; do it now, while they are in
    # step (later ones, e.g. orbax's, may come after loading data at different speeds).
    from jax.experimental import multihost_utils
    multihost_utils.sync_global_devices("mango_jax: processes joined")


class Interrupt:
    """SIGINT sets a flag the loop checks, so Ctrl-C ends with a checkpoint, not a traceback."""

    def __init__(self):
        self.hit = False

    def __enter__(self):
        try:
            self._old = signal.signal(signal.SIGINT, self._on)
        except ValueError:        # not the main thread: leave SIGINT alone
            self._old = None
        return self

    def _on(self, *_):
        if self.hit:
            raise KeyboardInterrupt
        self.hit = True
        print("\ninterrupt: saving a checkpoint (press Ctrl-C again to abort)", file=sys.stderr)

    def __exit__(self, *exc):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)


def truncate_metrics(path: Path, step: int) -> int:
    """Drop the rows of ``metrics.jsonl`` logged after ``step`` (the restored checkpoint): a run
    killed between a log row and the next checkpoint redoes those steps, and would otherwise log
    them twice. A torn last line (killed mid-write) is dropped too. Returns the rows dropped."""
    path = Path(path)
    if not path.is_file():
        return 0
    keep, dropped = [], 0
    for line in path.read_text().splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            dropped += 1
            continue
        if row.get("step", 0) > step:
            dropped += 1
        else:
            keep.append(line)
    if dropped:
        from mango_jax.assets.fileio import atomic_write
        atomic_write(path, "".join(k + "\n" for k in keep))
    return dropped


class MetricsWindow:
    """The metrics of the steps since the last log row (sums on the device), recorded with every
    checkpoint in ``<workdir>/metrics_window.json``, so that a run resumed between two rows logs
    its next row over every step since the previous one, as an unbroken run does. A resume
    without that record (a checkpoint of an older version) off the log grid marks the window
    partial: its row is not written rather than written over fewer steps."""

    FILE = "metrics_window.json"

    def __init__(self, workdir: Path, start: int, log_every: int, write: bool = True):
        import jax.numpy as jnp
        self.path, self.write = Path(workdir) / self.FILE, write   # write: this process keeps the file
        saved = self._read().get(str(start)) if start else None
        if saved is None:
            self.acc, self.n, self.partial = None, 0, start % log_every != 0
        else:           # metrics are float32 scalars: their sums restore exactly
            self.acc = {k: jnp.asarray(v, jnp.float32) for k, v in saved["sum"].items()} or None
            self.n, self.partial = saved["n"], saved["partial"]

    def _read(self) -> dict:
        try:
            return json.loads(self.path.read_text())
        except (OSError, ValueError):
            return {}

    def add(self, m: dict) -> None:
        import jax
        import jax.numpy as jnp
        self.acc = m if self.acc is None else jax.tree_util.tree_map(jnp.add, self.acc, m)
        self.n += 1

    def mean(self) -> dict | None:
        """The window's means on the host (None for a partial window); opens a new window."""
        import jax
        row = None if self.partial else {k: float(v) / self.n for k, v in jax.device_get(self.acc).items()}
        self.acc, self.n, self.partial = None, 0, False
        return row

    def save(self, step: int, keep: set[int]) -> None:
        """Record the open window at checkpoint ``step``; records of steps not in ``keep`` go."""
        import jax

        from mango_jax.assets.fileio import atomic_write
        rec = {s: v for s, v in self._read().items() if s.isdigit() and int(s) in keep}
        sums = {} if self.acc is None else {k: float(v) for k, v in jax.device_get(self.acc).items()}
        rec[str(step)] = {"n": self.n, "partial": self.partial, "sum": sums}
        if self.write:
            atomic_write(self.path, json.dumps(rec) + "\n")


def save_or_stop(mngr, state, done: int, total: int, every: int, t_start: float, time_limit_s: float,
                 interrupted: bool, to_host: bool = False,
                 window: MetricsWindow | None = None, stop_at_step: int = 0) -> str | None:
    """Checkpoint every ``every`` steps, at the last step and before a stop; returns why the loop
    must stop ("time_limit", "step_limit", "interrupt") or None. to_host: copy the state to the
    host first (only when it is saved: a copy every step would stall the device). window: recorded
    with the save. stop_at_step > 0: stop at that step (a benchmark's slice of a full schedule)."""
    import time

    import jax
    import orbax.checkpoint as ocp
    out_of_time = time_limit_s > 0 and time.perf_counter() - t_start > time_limit_s
    at_limit = 0 < stop_at_step <= done < total
    if done % every == 0 or done == total or out_of_time or at_limit or interrupted:
        if window is not None:      # before the save: a checkpoint never lacks its window
            window.save(done, set(mngr.all_steps()) | {done})
        mngr.save(done, args=ocp.args.StandardSave(jax.device_get(state) if to_host else state), force=True)
    return ("time_limit" if out_of_time else "step_limit" if at_limit else "interrupt" if interrupted
            else None)
