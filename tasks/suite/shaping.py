"""The suite's reward shaping: :func:`closeness`, a dense reward that keeps paying all the way in.

dm_control's ``rewards.tolerance`` with the long-tailed ``reciprocal`` sigmoid, 1/2 at its
margin, is 1 / (1 + d / margin): it halves where the distance doubles past the margin, so on
its own it either pays little near the goal (a long margin) or nothing far from it (a short one).
:func:`closeness` averages a short and a long one, so that every halving of the distance, far
or near, is worth a clear step (the README's table, :func:`reward_table`, for reach).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from dm_control.utils import rewards

TABLE_DISTANCES = (0.300, 0.100, 0.050, 0.020, 0.010)
"""[m] The distances the README tabulates the reward at."""


def closeness(distance: float, near: float, far: float) -> float:
    """In (0, 1]: 1 at zero ``distance`` [m], the mean of two reciprocal tolerances, 1/2 at
    ``near`` [m] and at ``far`` [m] (``near`` < ``far``)."""
    short = rewards.tolerance(distance, bounds=(0.0, 0.0), margin=near, sigmoid="reciprocal", value_at_margin=0.5)
    long = rewards.tolerance(distance, bounds=(0.0, 0.0), margin=far, sigmoid="reciprocal", value_at_margin=0.5)
    return 0.5 * float(short + long)


def reward_table(reward: Callable[[float], float], distances: Sequence[float] = TABLE_DISTANCES) -> str:
    """A markdown table of ``reward(distance [m])`` per step at ``distances`` (shown in mm)."""
    head = "| distance to the target [mm] | " + " | ".join(f"{1000 * d:g}" for d in distances) + " |"
    rule = "| --- |" + " ---: |" * len(distances)
    row = "| reward per step | " + " | ".join(f"{reward(d):.3f}" for d in distances) + " |"
    return "\n".join((head, rule, row))
