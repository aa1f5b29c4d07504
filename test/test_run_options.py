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

"""The one table of run options: typed, ranged, read by the composer and the launch arguments."""
import pytest
from resilient_mas_ros.launch_specs import run_parameters
from resilient_mas_ros.run_options import RUN_OPTIONS


def test_every_option_is_typed_and_named_once():
    names = [o.name for o in RUN_OPTIONS]
    params = [o.param for o in RUN_OPTIONS]
    assert len(set(names)) == len(names) and len(set(params)) == len(params)
    for o in RUN_OPTIONS:
        assert o.kind in (int, float, str) and isinstance(o.default, o.kind), o
        assert o.text and o.name.isidentifier() and o.param.isidentifier(), o


def test_the_composer_types_every_given_option_as_its_parameter():
    given = {o.name: ('realtime' if o.name == 'mode' else 'theorem4' if o.kind is str else '7')
             for o in RUN_OPTIONS}
    p = run_parameters('/x.yaml', given)
    assert p['scenario'] == '/x.yaml'
    for o in RUN_OPTIONS:
        assert p[o.param] == o.kind(given[o.name]) and type(p[o.param]) is o.kind, o
    empty = run_parameters('/x.yaml', {o.name: '' for o in RUN_OPTIONS if o.name != 'mode'})
    assert empty == {'scenario': '/x.yaml', 'mode': 'lockstep'}   # '' = not given


def test_every_number_has_a_range_holding_its_default_and_what_the_cli_accepts():
    for o in RUN_OPTIONS:
        if o.kind is str:
            continue
        lo, hi = o.limits
        assert lo <= o.default <= hi and type(lo) is type(hi) is o.kind, o
        if not isinstance(o.check, tuple):
            assert lo <= o.check(str(hi)) <= hi, o


@pytest.mark.ros
def test_nodes_declare_the_ranges_and_refuse_a_value_outside(ros_env):
    """A run node's parameters carry the table's ranges (ros2 param describe shows them)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from resilient_mas_ros.nodes.run_params import declare_run_parameters, RunError

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = Node('ranges', context=ctx, parameter_overrides=[
            Parameter('scenario', value='paper_theorem4')])
        declare_run_parameters(node)
        seed = node.describe_parameter('seed')
        assert seed.read_only and [(r.from_value, r.to_value) for r in seed.integer_range] == \
            [(-1, 2**32 - 1)]
        rate = node.describe_parameter('realtime_rate').floating_point_range
        assert [(r.from_value, r.to_value) for r in rate] == [(0.0, 1e6)]
        bad = Node('ranges_bad', context=ctx, parameter_overrides=[
            Parameter('scenario', value='paper_theorem4'), Parameter('duration', value=-2.0)])
        with pytest.raises(RunError, match=r'parameter "duration" \(run length \[s\] .*\) must '
                                           r'be within \[0, 1e\+07\]'):
            declare_run_parameters(bad)
    finally:
        rclpy.shutdown(context=ctx)


def test_every_nodes_own_parameters_are_described_and_numbers_ranged():
    from resilient_mas_ros.nodes.follower import FOLLOWER_PARAMETERS
    from resilient_mas_ros.nodes.leader import LEADER_PARAMETERS
    from resilient_mas_ros.nodes.live_view import LIVE_PARAMETERS
    from resilient_mas_ros.nodes.monitor import MONITOR_PARAMETERS
    from resilient_mas_ros.nodes.recorder import RECORDER_PARAMETERS
    for row in FOLLOWER_PARAMETERS + LEADER_PARAMETERS + MONITOR_PARAMETERS + \
            RECORDER_PARAMETERS + LIVE_PARAMETERS:
        name, default, text = row[:3]
        assert text and len(row) in (3, 4), row
        if type(default) in (int, float):
            lo, hi = row[3]
            assert lo <= default <= hi, row


@pytest.mark.ros
def test_a_nodes_own_parameter_out_of_range_is_refused_by_name(ros_env):
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from resilient_mas_ros.nodes.leader import LEADER_PARAMETERS
    from resilient_mas_ros.nodes.run_params import declare_node_parameters, RunError

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        ok = declare_node_parameters(Node('own', context=ctx), LEADER_PARAMETERS)
        assert ok['window'] == 20 and ok['clients'] == ['']
        bad = Node('own_bad', context=ctx, parameter_overrides=[Parameter('window', value=0)])
        with pytest.raises(RunError, match=r'parameter "window" \(lockstep: .*\) must be within '
                                           r'\[1, 1000000\]'):
            declare_node_parameters(bad, LEADER_PARAMETERS)
    finally:
        rclpy.shutdown(context=ctx)
