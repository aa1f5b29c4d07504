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

"""The trajectory log keeps copies of every step's series, in the simulator's names."""
import numpy as np

from resilient_mas_ros.core.trajectory_log import SERIES, TrajectoryLog


def test_series_are_copies_with_time_and_ticks():
    log = TrajectoryLog(2)
    x = np.array([1.0, 2.0])
    for k in range(3):
        log.measured(x, x + 0.5, np.zeros(2), np.array([k, k]))
        x += 1.0                                   # the plant's own array changes in place
        log.stepped(np.array([0.1]), np.array([0.2]), np.array([0.1]),
                    None if k else np.array([9.0, 9.0]))
    log.tick(1_000, 2)
    out = log.arrays(k_first=10, step_ns=1_000_000)
    assert set(SERIES) <= set(out)
    assert out['x'].tolist() == [[1.0, 2.0], [2.0, 3.0], [3.0, 4.0]]
    assert np.allclose(out['t'], [0.010, 0.011, 0.012])
    assert out['leader'][0].tolist() == [9.0, 9.0] and np.isnan(out['leader'][1:]).all()
    assert out['tick_ns'].tolist() == [1_000] and out['tick_steps'].tolist() == [2]
    empty = TrajectoryLog(1).arrays(0, 1)
    assert empty['tick_ns'].dtype == np.int64 and len(empty['t']) == 0


def test_save_writes_the_series_and_what_the_follower_adds(tmp_path):
    log = TrajectoryLog(1)
    log.measured(np.array([1.0]), np.array([1.5]), np.zeros(1), np.zeros(2))
    log.stepped(np.array([0.1]), np.array([0.2]), np.array([0.1]), None)
    log.save(tmp_path / 'f.npz', 5, 10_000_000, agent_id=3, protocol='theorem4', completed=True)
    f = np.load(tmp_path / 'f.npz')
    assert int(f['k_first']) == 5 and int(f['dt_ns']) == 10_000_000 and int(f['agent_id']) == 3
    assert str(f['protocol']) == 'theorem4' and bool(f['completed'])
    assert f['t'].tolist() == [0.05] and f['x'].tolist() == [[1.0]]
