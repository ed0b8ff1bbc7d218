r"""The bridge's safety policy: which torques reach the simulated motors.

ARCHITECTURE.md §2 and the graph protocol: a command that has the wrong length
or joint names, or holds NaN/inf, is never applied; a command older than
``command_timeout_sec`` of SIM time is not applied; in both cases the joint
damping torques

    tau = -d * qdot                                    (d = ``damping`` [N m s/rad])

are applied instead; any applied torque is clamped to ``[-tau_max, tau_max]``.
Every event is counted (the counters of kd_msgs/BridgeStatus).

Staleness: at the step from sim time t, the newest valid command with stamp s
is applied iff ``t - timeout <= s <= t``: a command from the future (s > t)
answers no state the controller has seen, so it is refused as well. A step
with no applicable command counts one ``late_commands`` event once a first
valid command was received since the last ``clear()`` (before that no
controller is connected: damping, counted nowhere, the status says so).

Times are integer nanoseconds, so that lockstep stamp equality is exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class SafetyCounters:
    """Event counters (cumulative since the node started)."""

    commands_applied: int = 0
    late_commands: int = 0
    wrong_length_commands: int = 0
    non_finite_commands: int = 0
    clamped_commands: int = 0


@dataclass(frozen=True)
class Selection:
    """The torque chosen for one step.

    Attributes:
        torque: (n,) torque to apply, clamped [N m].
        source: ``"command"`` or ``"damping"``.
        stamp_ns: stamp of the applied command (-1 for damping).
        clamped: at least one entry was clamped.
    """

    torque: np.ndarray
    source: str
    stamp_ns: int
    clamped: bool


class CommandGate:
    """Validates torque commands and selects the torque of every step (see module docstring).

    Args:
        joint_names: the robot's actuated joints in pinocchio order.
        tau_max: (n,) torque limits [N m].
        damping: joint damping d >= 0 [N m s/rad] (scalar or (n,)).
        timeout_ns: staleness limit in sim time [ns].
    """

    def __init__(
        self, joint_names: tuple[str, ...], tau_max: np.ndarray, damping: float | np.ndarray, timeout_ns: int
    ):
        self.joint_names = list(joint_names)
        self.tau_max = np.asarray(tau_max, dtype=float)
        self.damping = np.broadcast_to(np.asarray(damping, dtype=float), self.tau_max.shape).copy()
        self.timeout_ns = int(timeout_ns)
        self.counters = SafetyCounters()
        self._torque: np.ndarray | None = None
        self._stamp_ns = -1
        self._not_before_ns = -1
        self.received_any = False

    def clear(self, not_before_ns: int = -1) -> None:
        """Forget the last valid command (after a reset of the simulation).

        Commands stamped before ``not_before_ns`` answer states that no longer
        exist; ``submit`` ignores them from now on (not counted as bad).
        """
        self._torque = None
        self._stamp_ns = -1
        self._not_before_ns = int(not_before_ns)
        self.received_any = False

    @property
    def latest_stamp_ns(self) -> int:
        """Stamp of the newest valid command, -1 if none."""
        return self._stamp_ns

    def submit(self, stamp_ns: int, joint_names: list[str], torques: np.ndarray) -> str | None:
        """Offer a command; returns ``None`` if it is valid, else why it was rejected.

        ``joint_names`` must equal the robot's joint names in order (an empty
        list means "pinocchio order" and is accepted); ``torques`` must have one
        finite entry per joint.
        """
        torques = np.asarray(torques, dtype=float).reshape(-1)
        n = len(self.joint_names)
        if torques.size != n:
            self.counters.wrong_length_commands += 1
            return f"torques has {torques.size} entries, expected {n}"
        if joint_names and list(joint_names) != self.joint_names:
            self.counters.wrong_length_commands += 1
            return (
                f"joint_names {list(joint_names)[:4]}... do not match the robot's {self.joint_names[:4]}..."
            )
        bad = np.flatnonzero(~np.isfinite(torques))
        if bad.size:
            self.counters.non_finite_commands += 1
            return f"torques not finite at indices {bad.tolist()}"
        if stamp_ns < self._not_before_ns:
            return None  # valid, but answers a state from before the last reset: dropped
        if stamp_ns >= self._stamp_ns:
            self._torque = torques.copy()
            self._stamp_ns = int(stamp_ns)
        self.received_any = True
        return None

    def select(self, time_ns: int, joint_velocity: np.ndarray) -> Selection:
        """The torque for the step starting at sim time ``time_ns`` with joint rates ``joint_velocity``."""
        fresh = self._torque is not None and time_ns - self.timeout_ns <= self._stamp_ns <= time_ns
        if fresh:
            assert self._torque is not None
            raw = self._torque
            source, stamp = "command", self._stamp_ns
            self.counters.commands_applied += 1
        else:
            raw = -self.damping * np.asarray(joint_velocity, dtype=float)
            source, stamp = "damping", -1
            if self.received_any:
                self.counters.late_commands += 1
        torque = np.clip(raw, -self.tau_max, self.tau_max)
        clamped = bool(np.any(torque != raw))
        if clamped and source == "command":
            self.counters.clamped_commands += 1
        return Selection(torque=torque, source=source, stamp_ns=stamp, clamped=clamped)
