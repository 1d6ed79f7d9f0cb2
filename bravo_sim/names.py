"""The light names of bravo-sim, in one place: the arms, the drag models and the scenes a
model is chosen by, importable without MuJoCo or numpy (the command line checks its
arguments against them before it loads anything heavy).

Everything else takes these from here: the arm records (:mod:`bravo_sim.arm.arms`), the
model files (:mod:`bravo_sim.model_files`), :func:`bravo_sim.load_model`, the command line and
the suite; a test holds the heavy registries equal to them.
"""

from __future__ import annotations

ARM_NAMES = ("bravo7_2020", "bravo7_mk2", "bravo7_mk2_ft")
"""The arms: the 2020 Bravo 7 (the 2020 sheet; the default), the MKII of the 2022 sheet, and
the MKII with the force/torque sensor on link 6."""

DEFAULT_ARM = ARM_NAMES[0]
"""The arm every run, model and task uses unless told otherwise."""

DRAG_MODEL_NAMES = ("ellipsoid", "strip")
"""The drag modes: MuJoCo's ellipsoid fluid model per link (the default), or strip theory on
thin inertia-box plates."""

DEFAULT_DRAG_MODEL = DRAG_MODEL_NAMES[0]

SCENE_NAMES = ("tank", "arm")
"""The scenes: the tank with the arm in it (the default), or the arm alone (menagerie style)."""

DEFAULT_SCENE = SCENE_NAMES[0]

CURRENT_FIELD_NAMES = ("uniform", "ras", "grid")
"""The tank's water (:func:`bravo_sim.current_field`): one uniform current (MuJoCo's ``wind``,
the default), the rotational flow of a circular RAS tank, or a measured or computed field
read from a file."""

DEFAULT_CURRENT_FIELD = CURRENT_FIELD_NAMES[0]

FISH_DENSITY_NAMES = ("none", "low", "medium", "high")
"""Stocking densities of the ``ras`` field's fish factor on the mean flow (Plew et al. 2015)."""
