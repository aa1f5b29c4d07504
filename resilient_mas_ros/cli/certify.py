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
``resilient-mas certify``.

The measured L2 ratio beside the certified gamma and the H-infinity norm of the driven fault
channel (the work is in :mod:`resilient_mas_ros.core.l2gain`).
"""
import json

from .progress import DesignProgress
from .simulate import _Bar
from ..core.protocols import certifiable_protocols


def register(sub):
    """Add the ``certify`` subcommand."""
    p = sub.add_parser('certify', help='measure the L2 gain the H-infinity certificate bounds, '
                       'with the worst-direction fault input')
    p.add_argument('scenario', help='scenario YAML file (an H-infinity protocol: '
                   f'{", ".join(certifiable_protocols())})')
    p.add_argument('--channel', choices=('sensor', 'actuator', 'both'),
                   help="fault channel to drive (default: the protocol's H-infinity channels: "
                   'sensor for theorem2, both for theorem4)')
    p.add_argument('--length', type=float, default=60.0,
                   help='input window length [s] (default 60)')
    p.add_argument('--rise', type=float, default=10.0,
                   help='raised-cosine ramp at each end of the window [s] (default 10)')
    p.add_argument('--tail', type=float, default=30.0,
                   help='time after the window while the response decays [s] (default 30)')
    p.add_argument('--protocol', choices=certifiable_protocols(),
                   help="override the scenario's protocol")
    p.add_argument('--dt', type=float, help='override simulation.dt [s]')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.set_defaults(func=cmd_certify)


def _positive(name, v):
    from ..core.errors import ScenarioError
    if v is not None and not v > 0:
        raise ScenarioError(name, f'must be > 0, got {v}')


def cmd_certify(args):
    """Print the measured ratio beside gamma and the channel's H-infinity norm."""
    from ..core.design_files import design_for
    from ..core.l2gain import certify
    from ..core.scenario import load_scenario

    for name in ('length', 'rise', 'tail', 'dt'):
        _positive(f'--{name}', getattr(args, name))
    from ..core.errors import ScenarioError

    sc = load_scenario(args.scenario).with_overrides(protocol=args.protocol, dt=args.dt)
    with DesignProgress('certify', sc.design.hinf_time_budget) as progress:
        d = design_for(sc, progress=progress)
    bar = _Bar('certify')
    try:
        r = certify(sc, d, args.channel, args.length, args.rise, args.tail, progress=bar)
    except ScenarioError:
        raise
    except ValueError as exc:
        raise ScenarioError('', str(exc)) from None
    finally:
        bar.close()
    if args.json:
        r = dict(r, direction=[[c.real, c.imag] for c in r['direction']])
        print(json.dumps(r))
        return 0
    print(f'scenario {r["scenario"]}, protocol {r["protocol"]}, channel {r["channel"]}, '
          f'dt {r["dt"]:g} s')
    print(f'worst direction at {r["peak_frequency"]:.4f} rad/s, window {r["window_length"]:g} s '
          f'(ramps {r["window_rise"]:g} s) + {r["tail"]:g} s tail, on every follower')
    print(f'measured L2 ratio ||w|| / ||d||       {r["measured_ratio"]:.4f}   (per follower '
          + ', '.join(f'{v:.4f}' for v in r['measured_per_agent']) + ')')
    print(f'H-infinity norm of this channel      {r["channel_norm"]:.4f}   (from the matrices; '
          f'measured / norm = {r["measured_ratio"] / r["channel_norm"]:.4f})')
    print(f'certified gamma (Lemma 1)            {r["gamma_certified"]:.4f}   (achieved L2 gain '
          f'of the full d input {r["gamma_achieved"]:.4f})')
    print('what gamma bounds: ' + r['statement'])
    return 0
