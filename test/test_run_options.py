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

"""The one table of run options: typed, and read by the composer and the launch arguments."""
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
