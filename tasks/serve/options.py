"""What one served session is (:class:`ServeOptions`), importable without numpy or MuJoCo:
the command line checks its arguments against these before it loads anything heavy."""

from __future__ import annotations

import math
from dataclasses import dataclass

from bravo_sim.errors import InvalidArgumentError, UnknownNameError
from bravo_sim.names import ARM_NAMES, CURRENT_FIELD_NAMES, DEFAULT_ARM, DEFAULT_CURRENT_FIELD

SCENES = ("fish_pickup", "tank_cleaning", "empty")
"""The tank around the served arm: ``fish_pickup`` the dead smolt where the case study picks
it, ``tank_cleaning`` the wall patch drawn where the case study cleans it, ``empty`` the fish
out of the arm's reach (the far side of the tank)."""
DEFAULT_SCENE = "fish_pickup"

DEFAULT_HOST = "127.0.0.1"
"""Loopback unless the user asks for another address (``--udp 0.0.0.0:6789``)."""
DEFAULT_PORT = 6789
"""The real arm's UDP port (Reach's protocol notes; its ROS drivers' default)."""

DEFAULT_LIVE_PORT = 8765
"""The live view's TCP port, as ``bravo-sim run --live``'s (foxglove_bridge's default too)."""

DEFAULT_CURRENT = 0.3
"""[m/s] The case studies' current (within the 0.25-0.40 m/s of commercial RAS smolt tanks,
:data:`bravo_sim.tasks.scenarios.catalog.SCENARIOS`), along world +y as ``bravo-sim run``'s."""

MAX_LOGGED_DURATION = 3600.0
"""[s] The longest session a log records (simulated time): the recording is preallocated
(50 Hz ticks) and reconstructed when the session ends. A longer session runs on; its log
holds the first hour and says so."""

MAX_SPEED = 100.0
"""[-] The fastest pace asked for, simulated seconds per wall second: beyond it the loop runs
as fast as it can anyway (5-9x real time on this machine, benchmarks/serve_latency.py)."""


@dataclass(frozen=True)
class ServeOptions:
    """One served session.

    Attributes:
        host: UDP address to listen on (an IPv4 address or a host name).
        port: UDP port; 0 picks a free one (the session prints which).
        serial: Also open a pseudo-terminal speaking the protocol.
        arm: One of :data:`bravo_sim.names.ARM_NAMES`.
        scene: One of :data:`SCENES`.
        current: Water speed [m/s] along world +y (0: still water); with ``current_field="ras"``
            the rotational flow's speed at the wall at mid-depth.
        current_field: One of :data:`bravo_sim.names.CURRENT_FIELD_NAMES`: ``uniform`` (the
            current everywhere), ``ras`` (the tank's rotational flow), ``grid`` (``field_file``).
        field_file: The grid field's CSV or NPZ file (``grid`` only).
        speed: Pace, simulated seconds per wall second (1: real time).
        log: MCAP log path (must not exist), or None: no log.
        duration: Wall time [s] after which the session ends (exit 0), or None: until a signal.
        live: Also serve the session to Foxglove (WebSocket on 127.0.0.1), as ``bravo-sim run --live``.
        live_port: The live view's TCP port; 0 picks a free one (the session prints its URL).
    """

    host: str = DEFAULT_HOST
    port: int = DEFAULT_PORT
    serial: bool = False
    arm: str = DEFAULT_ARM
    scene: str = DEFAULT_SCENE
    current: float = DEFAULT_CURRENT
    current_field: str = DEFAULT_CURRENT_FIELD
    field_file: str | None = None
    speed: float = 1.0
    log: str | None = None
    duration: float | None = None
    live: bool = False
    live_port: int = DEFAULT_LIVE_PORT

    def __post_init__(self):
        if self.arm not in ARM_NAMES:
            raise UnknownNameError("arm", self.arm, ARM_NAMES)
        if self.scene not in SCENES:
            raise UnknownNameError("scene", self.scene, SCENES)
        if not isinstance(self.port, int) or not 0 <= self.port <= 65535:
            raise InvalidArgumentError(f"UDP port must be 0..65535 (0: any free port), got {self.port!r}")
        if not isinstance(self.live_port, int) or not 0 <= self.live_port <= 65535:
            raise InvalidArgumentError(f"live view port must be 0..65535 (0: any free port), got {self.live_port!r}")
        if not (math.isfinite(self.current) and self.current >= 0):
            raise InvalidArgumentError(f"current speed must be a finite number >= 0 m/s, got {self.current!r}")
        if self.current_field not in CURRENT_FIELD_NAMES:
            raise UnknownNameError("current field", self.current_field, CURRENT_FIELD_NAMES)
        if (self.current_field == "grid") != (self.field_file is not None):
            raise InvalidArgumentError("the grid current field takes its velocities from a field file, and only it takes one")
        if not (math.isfinite(self.speed) and 0 < self.speed <= MAX_SPEED):
            raise InvalidArgumentError(f"speed must be > 0 and <= {MAX_SPEED:g} (simulated s per wall s), got {self.speed!r}")
        if self.duration is not None and not (math.isfinite(self.duration) and self.duration > 0):
            raise InvalidArgumentError(f"duration must be a finite number > 0 s, got {self.duration!r}")


def parse_udp_address(text: str) -> tuple[str, int]:
    """``HOST:PORT`` (``127.0.0.1:6789``, ``0.0.0.0:6789``, ``localhost:0``) -> (host, port).

    Raises:
        InvalidArgumentError: Not HOST:PORT, or a port outside 0..65535 (the host itself is
            checked when the socket binds).
    """
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise InvalidArgumentError(f"UDP address must be HOST:PORT (e.g. 127.0.0.1:6789), got {text!r}")
    value = int(port)
    if value > 65535:
        raise InvalidArgumentError(f"UDP port must be 0..65535 (0: any free port), got {text!r}")
    return host, value
