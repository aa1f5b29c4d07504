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

"""``resilient-mas design``: design and certify the gains of a scenario (no ROS needed)."""
import json

import numpy as np

from .progress import DesignProgress
from ..core.design_files import compute_design, save_design
from ..core.scenario import load_scenario


def register(sub):
    """Add the ``design`` subcommand."""
    p = sub.add_parser('design', help='design and certify the gains of a scenario')
    p.add_argument('scenario', help='scenario YAML file, or a name in config/ (paper_theorem4)')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument('--write-gains', metavar='FILE',
                   help='also write the design as a gains file other processes can load')
    p.set_defaults(func=cmd_design)


def design_summary(d, scenario=None):
    """
    JSON-ready summary of a design (the keys ``resilient-mas design --json`` prints).

    With ``scenario``, also the H-infinity norms of the fault channels per unit of |d|.
    """
    from ..core.l2gain import CHANNELS, STATEMENT, channel_gain

    cert = d.hinf_certificate
    out = {
        'K': d.K.tolist(), 'c': d.c, 'c_min': d.c_min, 'F_o': d.F_o.tolist(),
        'F1': None if d.F1 is None else d.F1.tolist(),
        'F2': None if d.F2 is None else d.F2.tolist(),
        'hinf_gamma': None if cert is None else cert.gamma_achieved,
        'hinf_certified': bool(cert is not None and cert.certified),
        'closed_loop_max_real_eig': None if cert is None else cert.max_real_eig,
        'hinf_certificate': None if cert is None else cert.to_dict(),
        'hinf_method': None if d.hinf_info is None else d.hinf_info.get('method'),
        'hinf_error': d.hinf_error,
        'a_s': d.a_s, 'a_d': d.a_d,
        'P_s': d.P_s.tolist(), 'P_F2': None if d.P_F2 is None else d.P_F2.tolist(),
        'residuals': d.residuals, 'fingerprint': d.fingerprint,
        'hinf_statement': None if cert is None else STATEMENT,
    }
    if scenario is not None and d.F1 is not None:
        st, p = scenario.design, scenario.plant
        out['hinf_channel_norms'] = {
            ch: channel_gain(p.A, p.B, d.F1, d.F2, st.Qbar, st.Rbar, ch)['norm']
            for ch in CHANNELS}
    return out


def _fmt(M):
    return np.array2string(np.asarray(M), precision=4, suppress_small=True, max_line_width=99)


def cmd_design(args):
    """Print K, c and its bound, F_o, F1, F2, gamma and the certificate."""
    sc = load_scenario(args.scenario)
    with DesignProgress('design', sc.design.hinf_time_budget) as progress:
        d = compute_design(sc.plant, sc.graph, sc.design, progress=progress)
    if args.write_gains:
        save_design(d, args.write_gains)
    s = design_summary(d, sc)
    if args.json:
        print(json.dumps(s))
        return 0
    print(f'scenario {sc.name}: n = {sc.plant.n}, m = {sc.plant.m}, N = {sc.num_followers}')
    print(f'K   = {_fmt(d.K)}   (Riccati residual {d.residuals["riccati_12"]:.2e})')
    print(f'c   = {d.c}   bound (14): c > c_min = {d.c_min:.4f}')
    print(f'F_o =\n{_fmt(d.F_o)}')
    if d.F1 is None:
        print(f'H-infinity gains: not available: {d.hinf_error}')
        return 0
    c = d.hinf_certificate
    print(f'F1  =\n{_fmt(d.F1)}\nF2  =\n{_fmt(d.F2)}')
    print(f'H-infinity ({d.hinf_info.get("method")}): L2 gain gamma = {c.gamma_achieved:.4f}; '
          f'certified = {c.certified}')
    print(f'  A_F1 max Re eig = {c.max_real_eig:.4f}; Lemma 1 verified at gamma = {c.gamma:.4f}: '
          f'residual (20) {c.residual_20:.1e}, (21) {c.residual_21:.1e}, min eig P '
          f'{c.p_min_eig:.3g}')
    print('  What gamma bounds: ' + s['hinf_statement'])
    norms = s['hinf_channel_norms']
    print('  Fault channels of (29), H-infinity norm per unit of |d| (at most gamma): '
          f'sensor (d = [I; I] d(delta_s)/dt) {norms["sensor"]:.4f}, actuator '
          f'(d = [B; 0] delta_a) {norms["actuator"]:.4f}, both {norms["both"]:.4f}; '
          'measure them with resilient-mas certify')
    return 0
