"""Exceptions of the numeric core. Each subclasses a builtin so callers can catch broadly."""


class ScenarioError(ValueError):
    """A scenario file (or dict) is malformed or inconsistent; the message names the key."""

    def __init__(self, key, message):
        self.key = key
        super().__init__(f'{key}: {message}' if key else message)


class GraphError(ValueError):
    """The communication graph violates an assumption of the paper."""


class DesignError(ValueError):
    """A gain design failed or could not be certified."""


class ProtocolInputError(ValueError):
    """A protocol step got inputs of the wrong shape or from the wrong agents."""


class UnsafePathError(ValueError):
    """A path named by a scenario (or the user) would make the tools write where they must not."""


class CoordinationError(ValueError):
    """A coordination message (start, ready, progress) is malformed or implausible."""
