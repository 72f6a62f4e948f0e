"""The suite reads the repository's committed hands (``hands_mjcf/``) and the shared assets
(``../shared/assets``) wherever pytest is started from: the library finds both relative to the
working directory unless ``$MANGO_HANDS`` / ``$MANGO_ASSETS`` say otherwise, so set those here
(only when unset, and for assets only when no working-directory root exists)."""
import os
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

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
