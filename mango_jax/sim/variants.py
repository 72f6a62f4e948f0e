"""Variants of the simulation test for robust success (``benchmark.md`` 7; ``sim.evaluate_robust``).

A variant is one change to the nominal test that a careful reviewer could equally have chosen:
either one ``SimConfig`` field (set or scaled), or one change of how the scene is built (the
hand's collision geometry, the object's convex decomposition). Every hand gets the same
variants. A grasp is a *robust* success when it succeeds under the nominal test and under every
variant of the set.

The fixed set, :data:`ROBUST_VARIANTS` (rationale: ``experiments/results/robust.md``), spans the
axes on which an independent test of the committed grasps differed from this one:

=================  =======  ==========================================================
name               kind     change (nominal -> variant)
=================  =======  ==========================================================
hand_hulls         shape    hand collision: fitted primitive per link -> convex hull of
                            each link's mesh (<= 32 vertices, ``hand_hulls.py``)
object_16hulls     shape    object collision: 8-hull decomposition -> 16 hulls at a lower
                            concavity threshold (:data:`FINE_DECOMPOSITION`)
kp_x0.5            data     hand joint servo gain ``joint_kp`` x 0.5 (damping stays critical)
kp_x2              data     ``joint_kp`` x 2
step_2ms           data     integrator step 5 ms -> 2 ms (same durations, 2.5x the steps)
impratio_1         data     ``impratio`` 3 -> 1 (MuJoCo's default)
=================  =======  ==========================================================

"data" variants change only arrays of the MJX model (and host-side values), so on MJX they share
the nominal scene's compilation (``mjx_batch.DATA_FIELDS``); "shape" variants change the geoms
(types, counts, mesh data) and get their own padded shape and compilation per hand.

This module imports no simulation code (``sim.robust`` imports it).
"""
from __future__ import annotations

import dataclasses

from mango_jax import objects as objects_lib

# The finer object decomposition: twice the hull bound at a lower CoACD concavity threshold,
# the same 32-vertex bound per hull (so one hull's padded MJX shape is unchanged).
FINE_DECOMPOSITION = objects_lib.DecompositionConfig(max_hulls=16, threshold=0.08)


@dataclasses.dataclass(frozen=True)
class Variant:
    """One change to the nominal simulation test.

    name: short id (file keys, tables). set: ((SimConfig field, value), ...) set absolutely;
    scale: ((SimConfig field, factor), ...) multiplied onto the base config's value;
    hand_collision: 'primitives' (nominal) or 'hulls'; decomposition: the object's
    ``objects.DecompositionConfig`` (None: nominal). description: one line for tables.
    """
    name: str
    description: str
    set: tuple = ()
    scale: tuple = ()
    hand_collision: str = "primitives"
    decomposition: objects_lib.DecompositionConfig | None = None

    @property
    def kind(self) -> str:
        """'shape' if the scene's geoms change (own MJX compilation), else 'data'."""
        return "shape" if (self.hand_collision != "primitives" or self.decomposition is not None) else "data"

    def config_fields(self) -> tuple[str, ...]:
        return tuple(f for f, _ in self.set) + tuple(f for f, _ in self.scale)

    def sim_config(self, base):
        """The variant's SimConfig from the nominal ``base``."""
        kw = {f: v for f, v in self.set}
        kw.update({f: getattr(base, f) * k for f, k in self.scale})
        return dataclasses.replace(base, **kw) if kw else base

    def scene_kwargs(self) -> dict:
        """Keyword arguments of ``sim.make_scene`` for this variant's scene."""
        return dict(hand_collision=self.hand_collision, decomposition=self.decomposition)


ROBUST_VARIANTS: tuple[Variant, ...] = (
    Variant("hand_hulls", "hand collision as each link's mesh hull (<= 32 vertices)",
            hand_collision="hulls"),
    Variant("object_16hulls", "object as a finer decomposition (<= 16 hulls, threshold 0.08)",
            decomposition=FINE_DECOMPOSITION),
    Variant("kp_x0.5", "hand joint gains x 0.5", scale=(("joint_kp", 0.5),)),
    Variant("kp_x2", "hand joint gains x 2", scale=(("joint_kp", 2.0),)),
    Variant("step_2ms", "2 ms integrator step", set=(("timestep", 0.002),)),
    Variant("impratio_1", "impratio 1", set=(("impratio", 1.0),)),
)


def by_name(names) -> tuple[Variant, ...]:
    """Variants of ROBUST_VARIANTS by name (a list or a comma-separated string)."""
    if isinstance(names, str):
        names = [n for n in names.split(",") if n]
    table = {v.name: v for v in ROBUST_VARIANTS}
    unknown = [n for n in names if n not in table]
    if unknown:
        raise KeyError(f"unknown variants {unknown}; known: {list(table)}")
    return tuple(table[n] for n in names)
