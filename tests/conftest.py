"""The suite reads the repository's committed hands (``hands_mjcf/``) and the shared assets
(``../shared/assets``) wherever pytest is started from: the library finds both relative to the
working directory unless ``$MANGO_HANDS`` / ``$MANGO_ASSETS`` say otherwise, so set those here
(only when unset, and for assets only when no working-directory root exists)."""
import os
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

# One persistent XLA compilation cache for the whole suite (both xdist workers and the CLI
# subprocesses the tests start inherit it): many files compile the same programs (MJX rollouts,
# the field model's steps, synthesize) in separate processes, and on a 2-core CPU those
# compilations are most of the suite's time. Entries are keyed by the program and the versions,
# so a stale one is never used; an explicit $JAX_COMPILATION_CACHE_DIR wins.
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", str(REPO / ".pytest_cache" / "jax"))
os.environ.setdefault("MANGO_HANDS", str(REPO / "hands_mjcf"))
if "MANGO_ASSETS" not in os.environ:
    from mango_jax import assets
    try:
        assets.asset_root()
    except assets.AssetError:
        for root in (REPO / "assets", REPO.parent / "shared" / "assets"):
            if root.is_dir():
                os.environ["MANGO_ASSETS"] = str(root)
                break



# The slowest files first. `make test` runs two xdist workers with --dist loadfile
# --no-loadscope-reorder, which hands whole files out in collection order (xdist's default order,
# most tests first, sent the one-test multi-process file last); alphabetically the two slowest
# (the MJX simulation tests and the synthesiser's) came last, so one worker ran them alone.
_SLOW_FIRST = ("test_sim.py", "test_synth.py", "test_distributed.py", "test_field_model.py",
               "test_graspdata.py", "test_realise.py")


def pytest_collection_modifyitems(session, config, items):
    rank = {name: i for i, name in enumerate(_SLOW_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))    # stable: the rest keep their order
