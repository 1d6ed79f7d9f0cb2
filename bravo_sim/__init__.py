"""bravo-sim: the Blueprint Lab Reach Bravo 7 underwater arm in a smolt tank, in MuJoCo.

Layers: ``bravo_sim`` (model, water, kinematics, references) knows nothing of
``controllers`` or ``tasks`` and never imports dm_control.

The names below load on first use (PEP 562), so that ``import bravo_sim``, ``import
bravo_sim.errors`` or the command line's ``--help`` do not pay for importing MuJoCo and numpy
(a test holds ``import bravo_sim`` to that, and every name of ``__all__`` to resolving).
They are listed by the module that defines them:

* :mod:`bravo_sim.names`: the light names of the arms, drag models and scenes;
* :mod:`bravo_sim.model`: loading a model, the names and indices of its elements, the arm's
  state views, poses;
* :mod:`bravo_sim.water.forces`: the water's generalized forces on the arm, split by cause;
* :mod:`bravo_sim.flow`: the tank's current fields (``current_field``) and the per-tick
  forcing that makes each link feel the flow where it is (``FieldForcing``).
"""

from __future__ import annotations

import importlib
import logging

from bravo_sim.errors import BravoSimError, InvalidArgumentError, UnknownNameError  # noqa: F401 (the package API)

logging.getLogger(__name__).addHandler(logging.NullHandler())

_LAZY = {
    "bravo_sim.names": (
        "ARM_NAMES",
        "DEFAULT_ARM",
        "DEFAULT_DRAG_MODEL",
        "DEFAULT_SCENE",
        "DRAG_MODEL_NAMES",
        "SCENE_NAMES",
        "CURRENT_FIELD_NAMES",
    ),
    "bravo_sim.flow.factory": ("current_field",),
    "bravo_sim.flow.forcing": ("FieldForcing",),
    "bravo_sim.model": (
        "ARM_ACTUATORS",
        "ARM_JOINTS",
        "ARMS",
        "BASE_BODY",
        "DRAG_MODELS",
        "FINGER_BODIES",
        "FISH_BODY",
        "FISH_JOINT",
        "FLANGE_SITE",
        "HYDRO_BODIES",
        "JAW_ACTUATOR",
        "JAW_JOINTS",
        "LINK_BODIES",
        "SCENES",
        "TCP_SITE",
        "ArmIndex",
        "ArmViews",
        "Pose",
        "current_velocity",
        "displaced_volume",
        "flange_pose",
        "load_model",
        "model_path",
        "moving_mass",
        "set_current",
        "site_pose",
        "tcp_pose",
    ),
    "bravo_sim.water.forces": ("HydroForceProbe", "HydroForces", "hydro_forces"),
}
_MODULE_OF = {name: module for module, names in _LAZY.items() for name in names}

__all__ = sorted(["BravoSimError", "InvalidArgumentError", "UnknownNameError", *_MODULE_OF])


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'bravo_sim' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later lookups skip this hook
    return value


def __dir__() -> list[str]:
    return __all__
