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

"""Telemetry steps: the divisor of the step rate, the steps that carry telemetry."""
import numpy as np
import pytest

from resilient_mas_ros.core.telemetry import (DEFAULT_RATE, is_telemetry_step, telemetry_every,
                                              telemetry_steps)


@pytest.mark.parametrize('step_ns,rate,every', [
    (1_000_000, DEFAULT_RATE, 10),      # 1 ms lockstep: every 10th step at 100 Hz
    (10_000_000, DEFAULT_RATE, 1),      # 100 Hz realtime: every step
    (1_000_000, 0.0, 1), (1_000_000, -1.0, 1), (1_000_000, 5000.0, 1),
    (1_000_000, 1000.0, 1), (1_000_000, 250.0, 4), (1_000_000, 1.0, 1000),
    (10_000_000, 50.0, 2), (2_000_000, 125.0, 4),
])
def test_telemetry_every_divides_the_step_rate(step_ns, rate, every):
    assert telemetry_every(step_ns, rate) == every


@pytest.mark.parametrize('step_ns,rate', [(1_000_000, 300.0), (10_000_000, 30.0),
                                          (1_000_000, 333.0)])
def test_a_rate_that_does_not_divide_is_one_clear_line(step_ns, rate):
    with pytest.raises(ValueError, match='must divide the step rate') as exc:
        telemetry_every(step_ns, rate)
    assert '\n' not in str(exc.value)


def test_telemetry_steps_are_the_multiples_and_the_last():
    np.testing.assert_array_equal(telemetry_steps(25, 10), [0, 10, 20, 25])
    np.testing.assert_array_equal(telemetry_steps(30, 10), [0, 10, 20, 30])
    np.testing.assert_array_equal(telemetry_steps(3, 1), [0, 1, 2, 3])
    K, every = 2000, 10
    got = [k for k in range(K + 1) if is_telemetry_step(k, every, K)]
    np.testing.assert_array_equal(got, telemetry_steps(K, every))
    assert len(got) == 201
