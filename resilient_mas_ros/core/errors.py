# Copyright 2026 The resilient_mas_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The exceptions of the package: one root, :class:`ResilientMasError`.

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
