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

"""The lockstep inbox: a step is taken only once complete, and each sample once."""
import numpy as np
import pytest

from resilient_mas_ros.core.lockstep_inbox import LockstepInbox


def test_a_step_is_taken_once_complete_in_any_arrival_order():
    box = LockstepInbox([2, 3], pinned=True)
    assert box.take(0) is None
    assert box.missing(0) == ['follower 2', 'follower 3', 'the leader',
                              'the lockstep window from the leader (a slower agent holds it)']
    box.put_shared(3, 1, np.array([3.1]))     # ahead of need
    box.put_shared(3, 0, np.array([3.0]))
    box.put_leader(0, np.array([0.0]))
    box.open_window(5)
    assert box.missing(0) == ['follower 2'] and box.take(0) is None
    box.put_shared(2, 0, np.array([2.0]))
    shared, leader = box.take(0)
    assert {j: v.tolist() for j, v in shared.items()} == {2: [2.0], 3: [3.0]}
    assert leader.tolist() == [0.0]
    assert box.take(0) is None and box.missing(0) == ['follower 2', 'follower 3', 'the leader']
    assert box.missing(1) == ['follower 2', 'the leader']   # 3's step-1 sample is kept


def test_the_window_bounds_the_steps_and_never_closes():
    box = LockstepInbox([], pinned=False)
    assert box.take(0) is None
    box.open_window(2)
    box.open_window(1)                     # a late, smaller window changes nothing
    assert box.window == 2
    assert box.take(2) == ({}, None) and box.take(3) is None


@pytest.mark.parametrize('pinned', [False, True])
def test_an_unpinned_follower_needs_no_leader(pinned):
    box = LockstepInbox([1], pinned=pinned)
    box.open_window(0)
    box.put_shared(1, 0, np.array([1.0]))
    got = box.take(0)
    assert (got is None) == pinned
