"""Assets: where the inputs live (hand URDFs, object meshes, splits), package data, atomic writes.

- :mod:`.paths`: package data through ``importlib.resources``, the default output root;
- :mod:`.resolve`: the asset root, hand URDFs, object meshes, benchmark splits (host side);
- :mod:`.manifest`: ``make assets``, the manifest's files downloaded, verified and converted;
- :mod:`.fileio`: atomic file writes, used by every stage;
- :mod:`.cli`: ``python -m mango_jax assets download``.
"""
from mango_jax.assets.manifest import convert, download, file_sha256, load_manifest
from mango_jax.assets.paths import DEFAULT_OUT, MANIFEST_PATH, PACKAGE_DATA, SPLITS_PATH, package_data
from mango_jax.assets.resolve import (AssetError, all_objects, asset_root, candidate_roots, hand_urdf,
                                      list_hands, load_splits, object_path, split_hands,
                                      split_objects)

__all__ = ["AssetError", "DEFAULT_OUT", "MANIFEST_PATH", "PACKAGE_DATA", "SPLITS_PATH", "all_objects",
           "asset_root", "candidate_roots", "convert", "download", "file_sha256", "hand_urdf",
           "list_hands", "load_manifest", "load_splits", "object_path", "package_data",
           "split_hands", "split_objects"]
