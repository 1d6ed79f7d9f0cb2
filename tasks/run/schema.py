"""The schema of a run's metrics: what ``bravo-sim run --json`` prints, a sweep records per
run (with its parameters beside), and a log's ``/metrics`` holds (without the machine's
clocks, :data:`bravo_sim.tasks.run.metrics.WALL_CLOCK_KEYS`).

The metrics are plain JSON (a dict: that is what every consumer reads), typed here key by
key; ``tests/test_run_schema.py`` holds real runs to it. No value is NaN or infinite: what
cannot be measured is None.
"""

from __future__ import annotations

from typing import Literal, TypedDict

Status = Literal["ok", "failed", "diverged", "interrupted"]


class PhaseError(TypedDict):
    """How far the tool strayed from one phase's path (a line or the cleaning circle)."""

    max_path_error_mm: float
    """[mm] Largest distance of the tcp from the phase's path, at the 50 Hz ticks."""
    tolerance_mm: float
    """[mm] What the phase allows."""
    path: dict
    """The path itself (its kind and geometry [m]), as :meth:`as_dict` of the curve gives it."""


class _Required(TypedDict):
    scenario: str
    status: Status
    success: bool
    error: str | None
    rms_tcp_error_mm: float | None
    max_tcp_error_mm: float | None
    final_tcp_error_mm: float | None
    rms_joint_error_rad: float | None
    max_joint_error_rad: float | None
    max_torque_ratio: float | None
    time_in_saturation_s: float | None
    sim_time_s: float
    planned_limit_ratio: float | None
    torque_limits_nm: list[float]
    joint_limit_excess_rad: float
    deepest_unintended_contact_mm: float
    phases: dict[str, PhaseError]
    missed: list[str]
    holding_torque_ratio: float | None
    loop_wall_time_s: float
    loop_cpu_time_s: float
    reconstruction_wall_time_s: float
    reconstruction_cpu_time_s: float
    real_time_factor: float | None
    planning_time_s: float
    fish: list[float] | None
    patch: list[float] | None
    water: bool
    current_m_s: list[float]
    controller: str
    controller_model: str
    drag_factor: float | None
    seed: int
    turbulence: float
    turbulence_time_s: float
    encoder_noise_rad: float
    encoder_resolution_rad: float
    drag_model: str
    arm: str
    interrupted: bool
    log: str | None
    wall_time_s: float


class RunMetrics(_Required, total=False):
    """A run's metrics, in the order they are written.

    Always there:

    * ``scenario``, ``status`` (ok: every criterion met; failed: some missed; diverged: the
      simulation blew up; interrupted: SIGINT/SIGTERM), ``success`` (status is ok),
      ``error`` (why not, in words: the criteria missed or the divergence; None if ok);
    * tracking at the 50 Hz ticks (None when no tick was recorded): ``rms_tcp_error_mm``,
      ``max_tcp_error_mm``, ``final_tcp_error_mm`` [mm] against the desired tool position;
      ``rms_joint_error_rad``, ``max_joint_error_rad`` [rad]; ``max_torque_ratio``
      (largest |commanded torque| / motor limit [-], before saturation) and
      ``time_in_saturation_s`` [s];
    * ``sim_time_s`` [s] simulated; ``planned_limit_ratio`` (the planned reference's worst
      use of the velocity, acceleration and torque limits [-]); ``torque_limits_nm`` [N m];
      ``joint_limit_excess_rad`` [rad]; ``deepest_unintended_contact_mm`` [mm];
    * ``phases``: per-phase path errors (:class:`PhaseError`); ``missed``: each criterion
      missed, with its figure;
    * ``holding_torque_ratio`` (what the current needs at the start, over the motors [-]);
    * the machine's clocks [s] (wall and CPU): ``loop_*``, ``reconstruction_*``,
      ``real_time_factor`` (simulated over loop wall time [-]), ``planning_time_s``;
    * where it worked: ``fish`` [x m, y m, yaw rad] and ``patch`` [angle rad, height m,
      radius m] (None where unused);
    * the run's parameters: ``water``, ``current_m_s`` (world [m/s]), ``controller``,
      ``controller_model``, ``drag_factor`` (nominal model only), ``seed``, ``turbulence``,
      ``turbulence_time_s``, ``encoder_noise_rad``, ``encoder_resolution_rad``,
      ``drag_model``, ``arm``; ``interrupted``;
    * ``log`` (its path, or None) and ``wall_time_s`` (the loop's start to the log's end).

    Only where they apply: the keys of this class.
    """

    fish_to_tcp_mm: float
    """[mm] fish_pickup: the fish's centre from the tcp at the end."""
    fish_lifted_mm: float
    """[mm] fish_pickup: how far the fish's centre rose above where it lay."""
    thesis: dict
    """The thesis replays: the thesis' own figures the run is held to."""
    grasp_tilt_rad: float
    """[rad] The leaning pick the planner chose where jaws-down could not work."""
    radius_cut_from_m: float
    """[m] The cleaning circle's asked radius, cut to what fits."""
    notes: list[str]
    """What the planner chose, in words."""
    log_wall_time_s: float
    """[s] Writing the log (with a log)."""
    log_cpu_time_s: float
    """[s] Its CPU time."""
    output_error: str
    """An output that could not be written (exit code 4)."""
    plots: list[str]
    """``bravo-sim run --plots``: the PNGs written."""
    current_field: dict
    """A non-uniform current field's parameters (``kind``, and the ``ras`` field's
    ``speed_m_s``, ``core_radius_m``, ``roughness_m``, ``layer_thickness_m``, ``inflow``,
    ``fish``, ``clockwise``, or the ``grid`` field's ``source`` and ``points``); then
    ``current_m_s`` is the velocity the speed came from."""


REQUIRED_KEYS = tuple(_Required.__annotations__)
"""Keys every run's metrics hold, in their order."""

OPTIONAL_KEYS = tuple(k for k in RunMetrics.__annotations__ if k not in REQUIRED_KEYS)
"""Keys a run's metrics hold where they apply."""
