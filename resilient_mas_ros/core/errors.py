"""The exceptions of the package: one root, :class:`ResilientMasError`.

Every error class of the package (here and in the other modules) derives from the root *and*
from a builtin (``ValueError``, ``RuntimeError``, ...), so ``except ResilientMasError`` catches
every error the package raises on purpose, and existing ``except ValueError`` code keeps working.
"""
from __future__ import annotations


class ResilientMasError(Exception):
    """Root of every error this package raises on purpose; the message is for a human."""


class ScenarioError(ResilientMasError, ValueError):
    """A scenario file (or dict) is malformed or inconsistent; the message names the key."""

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        super().__init__(f'{key}: {message}' if key else message)


class GraphError(ResilientMasError, ValueError):
    """The communication graph violates an assumption of the paper."""


class DesignError(ResilientMasError, ValueError):
    """A gain design failed or could not be certified."""


class ProtocolInputError(ResilientMasError, ValueError):
    """A protocol step got inputs of the wrong shape or from the wrong agents."""


class UnsafePathError(ResilientMasError, ValueError):
    """A path named by a scenario (or the user) would make the tools write where they must not."""


class CoordinationError(ResilientMasError, ValueError):
    """A coordination message (start, ready, progress) is malformed or implausible."""
