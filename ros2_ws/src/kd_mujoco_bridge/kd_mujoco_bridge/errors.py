"""Errors of the MuJoCo bridge (subclasses of ``kd_core.errors.KdError``)."""

from __future__ import annotations

from kd_core.errors import KdError


class BridgeError(KdError):
    """Base class of the bridge's errors."""


class InvalidModel(BridgeError):
    """The MuJoCo model cannot be built or does not match the pinocchio robot."""


class InvalidState(BridgeError):
    """A configuration or velocity of the wrong size, non-finite, or with a bad quaternion."""


class InvalidCommand(BridgeError):
    """A torque command of the wrong length or with NaN/inf entries."""


class UnknownBody(BridgeError):
    """A body name that is not in the MuJoCo model."""


class InvalidConfiguration(BridgeError):
    """A bad start-up setting: terrain file, initial posture."""
