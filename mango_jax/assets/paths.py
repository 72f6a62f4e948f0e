"""Where the library reads its package data and where its stages write.

Package data (``mango_jax/data/``: manifest, splits, committed decompositions, Gaussians, grasp
set, releases) is found through ``importlib.resources``, so it resolves the same from a source
checkout and from an installed wheel; the library only reads it. Every stage writes under a root
its caller gives (``--out``), by default ``./runs`` (:data:`DEFAULT_OUT`), never into the package
or the repository unless an argument names that destination.
"""
from __future__ import annotations

import importlib.resources
from pathlib import Path

DEFAULT_OUT = Path("runs")


def package_data(*parts: str) -> Path:
    """Path of ``mango_jax/data/<parts...>`` (read-only; it may not exist)."""
    return Path(str(importlib.resources.files("mango_jax").joinpath("data", *parts)))


PACKAGE_DATA = package_data()
MANIFEST_PATH = package_data("manifest.json")
SPLITS_PATH = package_data("splits", "benchmark.json")
