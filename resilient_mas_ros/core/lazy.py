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
Imports paid for on first use.

``scipy.linalg`` costs about 0.3 s of CPU to import (it pulls numpy.f2py, numpy.ma and
numpy.testing in through scipy's array-API layer); the nodes that never design, discretize or
integrate (the fault injector, the monitor) then never pay it, at every start of every run.
"""
from types import ModuleType


def scipy_linalg() -> ModuleType:
    """Return ``scipy.linalg``, imported the first time it is asked for."""
    import scipy.linalg
    return scipy.linalg
