"""Grasp simulation test (``benchmark.md``, "Simulation test"): batched MJX and MuJoCo C.

One grasp ``q [Q]`` (the hand model's qpos) is tested as follows, the same on both paths:

1. Scene: the hand (collision geoms only) and the object as a free body at its mesh frame,
   density 500 kg/m^3, collision from its convex decomposition; gravity off; friction 3.0 on
   every hand and object geom.
2. Every hand joint gets a closing direction from the geometry (:func:`closing_directions`).
   Joints start at ``q_outer`` (25% of their range from q towards open) and their position
   targets are ``q_inner`` (15% towards closed); the wrist's six virtual joints are held at the
   grasp's wrist pose by position servos. One gain setting for every hand (:class:`SimConfig`).
3. Closing for ``close_time`` seconds, then a force ``push_scale * m * 9.81`` N at the object's
   centre of mass along +x, +y, +z, -x, -y, -z, ``push_time`` seconds each (``xfrc_applied``).
4. Success: the centre of mass ends within ``success_dist`` of where it was at the end of
   closing, the hand still touches the object, and the rollout did not diverge (NaN, huge
   velocities, or -- on the C path -- MuJoCo's silent state reset, seen as the time going back).

Two backends compute this: ``'mjx'`` (one jitted, vmapped ``lax.scan`` per chunk of grasps, for
accelerators) and ``'c'`` (``mujoco.rollout`` on CPU threads, the reference). ``'auto'`` picks
MJX when JAX has a GPU/TPU and C otherwise. The MJX path compiles once per hand (and config and
chunk size), not per object: the object's hulls are padded to a fixed shape (``HullPad``: 8
slots of 32-vertex hulls by default) and enter the compiled rollout as model data
(:mod:`.mjx_batch`). The C path builds the object's own model (its hulls only).
:func:`evaluate_many` judges several scenes of a hand in one call; on MJX their grasps share
batches (each grasp gathers its object's model), so objects with few grasps each fill a GPU.

Robust success (``benchmark.md`` 7): :func:`evaluate_robust` runs the nominal test and every
variant of :data:`ROBUST_VARIANTS` (:mod:`.variants`: hand collision as link-mesh
hulls, a 16-hull object decomposition, joint gains x0.5 and x2, a 2 ms step, impratio 1); a grasp
is robust when it succeeds under all of them. On MJX the variants that change only model data
(gains, step, impratio) run on the nominal scene's compilation; the two that change geoms get
their own padded shape. The nominal ``SimConfig`` defaults are untouched (labels carry them).

Stability: position servos on light finger links are the classic trap (stiff gains at ms steps
diverge, and MuJoCo C then resets the state, which reads as a perfect hold). Here every hand
joint gets armature ``joint_armature`` and a critically damped servo, so its natural frequency
``sqrt(kp / armature)`` times the time step stays far below the explicit-integration limit for
any link mass; damping is integrated implicitly (``implicitfast``).

Modules: :mod:`.config` (SimConfig, SimResult), :mod:`.scene` (the MuJoCo scene, host side),
:mod:`.controller` (closing directions, start pose), :mod:`.c_batch` and :mod:`.mjx_batch` (the
two backends), :mod:`.judge` (:func:`evaluate`), :mod:`.robust` (:func:`evaluate_robust`),
:mod:`.variants`, :mod:`.hand_hulls`, :mod:`.padding`, :mod:`.render`, :mod:`.grasps` (grasps of
mixed quality for testing the test) and :mod:`.cli` (``python -m mango_jax sim``).
"""
from mango_jax.sim.config import (CONTROL_SPEC, OBJECT_BODY, OBJECT_CONAFFINITY, OBJECT_CONTYPE,
                                  PROTOCOL_VERSION, PUSH_DIRS, STATE_SPEC, SimConfig, SimResult)
from mango_jax.sim.controller import closing_directions, initial_state
from mango_jax.sim.judge import (default_backend, evaluate, evaluate_many, mjx_compile_count,
                                 rollout_trajectory)
from mango_jax.sim.render import render_poses, render_strip
from mango_jax.sim.robust import RobustResult, evaluate_robust, variant_scene
from mango_jax.sim.scene import (C_COLLIDERS, HAND_COLLISIONS, Scene, make_scene, object_hulls, scene_model,
                                 set_c_collider)
from mango_jax.sim.variants import ROBUST_VARIANTS, Variant

__all__ = ["CONTROL_SPEC", "C_COLLIDERS", "HAND_COLLISIONS", "OBJECT_BODY", "OBJECT_CONAFFINITY", "OBJECT_CONTYPE",
           "PROTOCOL_VERSION", "PUSH_DIRS", "ROBUST_VARIANTS", "RobustResult", "STATE_SPEC", "Scene",
           "SimConfig", "SimResult", "Variant", "closing_directions", "default_backend", "evaluate",
           "evaluate_many", "evaluate_robust", "initial_state", "make_scene", "mjx_compile_count", "object_hulls",
           "render_poses", "render_strip", "rollout_trajectory", "scene_model", "set_c_collider", "variant_scene"]
