"""The controller's model of the arm, which can differ from the plant as a real one would.

All are the arm scene (no tank, no fish: the controller knows only its arm), with contacts,
joint limits and the fingers' coupling off.

* ``exact``: the plant's own physics (water, current). With a current field it has the wind
  at the arm's base, and the law subtracts the field's local correction, the plant's own
  (``InverseDynamicsController.know_force`` with ``bravo_sim.FieldForcing.known``).
* ``nominal``: what a careful engineer would have: +10 g on every link (the thesis' error),
  drag coefficients off by a settable factor, and the current unknown (still water).
* ``dry``: no water at all: a land-arm controller put under water.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

import bravo_sim
from bravo_sim import LINK_BODIES, UnknownNameError
from bravo_sim.mjcf import strip_plates as strip_drag
from bravo_sim.names import DEFAULT_ARM, DEFAULT_DRAG_MODEL
from bravo_sim.controllers.catalog import CONTROLLER_MODELS, NOMINAL_DRAG_FACTOR

NOMINAL_MASS_ERROR = 0.010
"""[kg] Added to every moving link in the nominal model (thesis section 8.2.1)."""


def _one_step_consistent(model: mujoco.MjModel) -> mujoco.MjModel:
    # mj_inverse then accounts for the integrator's implicit damping (the fingers'), so one
    # mj_step realises exactly the acceleration asked for. Not for TOPP-RA's planning model,
    # which needs continuous-time inverse dynamics.
    model.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE)
    # With contacts and joint limits off the only constraint left is the fingers' coupling
    # (a joint equality): its force acts on the finger dofs alone, so it changes no arm
    # torque (tests/test_control.py checks it bit for bit) but costs ~7 % of mj_inverse.
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    return model


def controller_model(
    kind: str,
    water: bool = True,
    current: Sequence[float] = (0.0, 0.0, 0.0),
    drag_factor: float = NOMINAL_DRAG_FACTOR,
    mass_error: float = NOMINAL_MASS_ERROR,
    drag: str = DEFAULT_DRAG_MODEL,
    arm: str = DEFAULT_ARM,
    current_field=None,
) -> mujoco.MjModel:
    """Build the controller's model.

    Args:
        kind: One of :data:`CONTROLLER_MODELS`.
        water: Whether the plant is in water.
        current: The plant's current [m/s]; only ``exact`` knows it.
        drag_factor: ``nominal``: factor on every fluid coefficient.
        mass_error: ``nominal``: mass added to each link [kg].
        drag: The plant's drag model (``bravo_sim.DRAG_MODELS``), which the controller shares.
        arm: The plant's arm (``bravo_sim.ARMS``), which the controller knows.
        current_field: The plant's current field instead of ``current``; only ``exact``
            knows it (its wind; the local part comes through ``know_force``).

    Raises:
        UnknownNameError: Unknown kind.
    """
    if kind not in CONTROLLER_MODELS:
        raise UnknownNameError("controller model", kind, CONTROLLER_MODELS)
    if current_field is not None:
        current = (0.0, 0.0, 0.0)
    if kind == "dry" or not water:
        return _one_step_consistent(bravo_sim.load_model(scene="arm", water=False, contacts=False, joint_limits=False, drag=drag, arm=arm))
    if kind == "exact":
        return _one_step_consistent(
            bravo_sim.load_model(scene="arm", water=True, current=current, contacts=False, joint_limits=False, drag=drag, arm=arm,
                                 current_field=current_field)
        )
    model = _one_step_consistent(bravo_sim.load_model(scene="arm", water=True, contacts=False, joint_limits=False, drag=drag, arm=arm))
    for name in LINK_BODIES:
        model.body_mass[model.body(name).id] += mass_error
    model.geom_fluid[:, 1:6] *= drag_factor  # the ellipsoid proxies' coefficients
    strip_drag.scale_plate_drag(model, drag_factor)  # the strip mode's plates (none in the ellipsoid mode)
    data = mujoco.MjData(model)
    mujoco.mj_setConst(model, data)
    assert np.all(model.body_mass >= 0)
    return model


def knows_the_field(kind: str) -> bool:
    """Whether the controller model ``kind`` knows a current field's local flow (only ``exact``)."""
    return kind == "exact"
