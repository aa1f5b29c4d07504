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
The design of a run, and design files.

:func:`compute_design` designs every gain of :mod:`.design` for a plant on a graph (the
expensive H-infinity methods cached as a JSON gains file, re-certified on load);
:func:`design_for` gives the design a run of a scenario needs, computed or loaded from the
run's design file (:func:`load_run_design`, which checks it belongs to the scenario);
:func:`save_design` / :func:`load_design` write and read designs safely.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, Optional, TYPE_CHECKING, Union
import warnings

import numpy as np

from .certificate import certify_sof, hinf_design
from .design import (
    adaptive_lyapunov, CouplingWarning, Design, DesignSettings, f2_lyapunov, lqr_gain,
    observer_gain, quiet_numerics
)
from .errors import DesignError, UnsafePathError
from .protocols import protocol_class
from .safe_files import is_within, read_json_file, write_json_file

if TYPE_CHECKING:   # annotations only
    from .graph import Graph
    from .plant import Plant
    from .scenario import Scenario

PathLike = Union[str, os.PathLike]


def default_cache_dir() -> Path:
    """Where expensive designs are cached: $RESILIENT_MAS_CACHE or ~/.cache/resilient_mas_ros."""
    env = os.environ.get('RESILIENT_MAS_CACHE')
    return Path(env) if env else Path.home() / '.cache' / 'resilient_mas_ros'


def compute_design(plant: Plant, graph: Graph, settings: DesignSettings, need_hinf: bool = False,
                   progress: Optional[Callable[[int, float], None]] = None,
                   cache_dir: Optional[PathLike] = None) -> Design:
    """
    Design every gain for ``plant`` on ``graph``; deterministic.

    The H-infinity part is attempted always; if it fails, ``hinf_error`` says why and
    ``need_hinf=True`` turns that into a :class:`DesignError`. Expensive H-infinity methods
    (``gamma_min``, ``iteration``) are cached as a JSON gains file, re-certified on load.
    """
    A, B = plant.A, plant.B
    c_min = graph.coupling_bound()
    if not settings.c > c_min:
        msg = f'coupling gain c = {settings.c} is not above the bound (14) c_min = {c_min:.4g}'
        if not settings.allow_low_coupling:
            raise DesignError(msg + ' (set design.allow_low_coupling: true to run anyway)')
        warnings.warn(msg, CouplingWarning, stacklevel=2)
    fp = settings.fingerprint(A, B, c_min)
    cache_file = None
    if settings.gains_file:
        cache_file = gains_file_path(settings)
    elif settings.hinf_method != 'pole_placement':
        cache_dir = Path(cache_dir or default_cache_dir())
        cache_dir.mkdir(parents=True, exist_ok=True)   # the project's own folder
        cache_file = cache_dir / f'design-{fp}.json'
    with quiet_numerics():
        K, P, r12 = lqr_gain(A, B, settings.Q, settings.R)
        F_o, P_o, r13 = observer_gain(A, settings.Q_o, settings.R_o)
        P_s, rs = adaptive_lyapunov(A, B, K, F_o, settings.Q_s)
    if cache_file is not None and os.path.lexists(cache_file):
        d = load_design(cache_file)
        if d.fingerprint != fp:
            if settings.gains_file:
                raise DesignError(f'gains file {cache_file} was designed for other settings '
                                  f'(fingerprint {d.fingerprint}, these settings {fp}); remove '
                                  'it or point design.gains_file elsewhere')
        else:
            _verify_loaded(d, cache_file, K, F_o, P_s, A, settings)
            return d
    d = Design(K=K, P=P, c=float(settings.c), c_min=c_min, F_o=F_o, P_o=P_o, P_s=P_s,
               a_s=float(settings.a_s), a_d=float(settings.a_d),
               residuals={'riccati_12': r12, 'riccati_13': r13, 'lyapunov_s': rs},
               fingerprint=fp)
    try:
        with quiet_numerics():
            F1, F2, cert, info = hinf_design(
                A, settings.Qbar, settings.Rbar, settings.hinf_method, settings.hinf_omega,
                settings.hinf_zeta, settings.hinf_gamma, settings.hinf_start,
                settings.hinf_maxiter, progress=progress, time_budget=settings.hinf_time_budget)
            P_F2, rf = f2_lyapunov(A, F1, F2, settings.Q_F2)
        d.F1, d.F2, d.P_F2, d.hinf_certificate, d.hinf_info = F1, F2, P_F2, cert, info
        d.residuals['lyapunov_f2'] = rf
    except DesignError as exc:
        if need_hinf:
            raise
        d.hinf_error = str(exc)
    if cache_file is not None:
        save_design(d, cache_file)
    return d


def gains_file_path(settings: DesignSettings) -> Path:
    """
    Where ``settings.gains_file`` lives; refuses a missing one outside the scenario's folder.

    A relative path is resolved against the scenario's folder (``settings.gains_dir``). An
    existing file is read wherever it is; a missing one is written only inside that folder, so
    a shared scenario file cannot make the tools write anywhere else.
    """
    path = Path(str(settings.gains_file)).expanduser()
    base = settings.gains_dir
    if base is not None and not path.is_absolute():
        path = Path(base) / path
    if base is not None and not os.path.lexists(path) and not is_within(path, base):
        raise UnsafePathError(f'design.gains_file {settings.gains_file} does not exist and lies '
                              f'outside the scenario folder {base}; refusing to write it there '
                              '(write it yourself with `resilient-mas design SCENARIO '
                              '--write-gains FILE`, or name a file inside the scenario folder)')
    return path


def _verify_loaded(d, path, K, F_o, P_s, A, settings):
    """Check that a loaded design matches the cheap parts recomputed here and re-certify."""
    for name, ref in (('K', K), ('F_o', F_o), ('P_s', P_s)):
        got = getattr(d, name)
        if got is None or got.shape != ref.shape or \
                not np.allclose(got, ref, rtol=1e-9, atol=1e-12):
            raise DesignError(f'gains file {path}: {name} does not match the design equations '
                              'for these settings (edited or corrupt file?)')
    if d.F1 is not None:
        cert = certify_sof(A, d.F1, d.F2, settings.Qbar, settings.Rbar)
        if not cert.certified:
            raise DesignError(f'gains file {path} holds uncertified H-infinity gains: '
                              + '; '.join(cert.reasons))


def design_for(scenario: Scenario, protocol: Optional[str] = None,
               progress: Optional[Callable[[int, float], None]] = None,
               design_file: Optional[PathLike] = None) -> Design:
    """
    Return the design a run of ``scenario`` needs.

    Return the design a run of ``scenario`` needs (H-infinity gains required when the protocol uses
    them, as its registry entry says).

    With ``design_file`` (the one design of a run, written by the process that started it) the
    design is loaded and checked (:func:`load_run_design`) instead of computed again.
    """
    protocol = protocol or scenario.protocol
    if design_file:
        return load_run_design(design_file, scenario, protocol)
    return compute_design(scenario.plant, scenario.graph, scenario.design,
                          need_hinf=protocol_class(protocol).needs_hinf(), progress=progress)


def load_run_design(path: PathLike, scenario: Scenario, protocol: Optional[str] = None) -> Design:
    """
    Load the design handed to this process and check it belongs to ``scenario``.

    The checks: its fingerprint equals the one of the scenario's design settings (plant,
    coupling bound of the graph, every weight and option), the cheap gains (K, F_o, P_s) match
    the design equations recomputed here, the H-infinity gains re-certify (as a cached gains
    file is checked), and the protocol finds every gain it needs. Raises DesignError otherwise.
    """
    d = load_design(path)
    settings, A, B = scenario.design, scenario.plant.A, scenario.plant.B
    fp = settings.fingerprint(A, B, scenario.graph.coupling_bound())
    if d.fingerprint != fp:
        raise DesignError(f'design file {path} was made for other settings (fingerprint '
                          f'{d.fingerprint}; scenario {scenario.name} has {fp}): start every '
                          'process of a run with the same scenario and design file')
    K, _, _ = lqr_gain(A, B, settings.Q, settings.R)
    F_o, _, _ = observer_gain(A, settings.Q_o, settings.R_o)
    P_s, _ = adaptive_lyapunov(A, B, K, F_o, settings.Q_s)
    _verify_loaded(d, path, K, F_o, P_s, A, settings)
    protocol_class(protocol or scenario.protocol).check_design(d)
    return d


def _is_design_dict(obj):
    """Return True for the JSON of a design this project wrote (the keys every design has)."""
    return isinstance(obj, dict) and {'K', 'c_min', 'fingerprint'} <= obj.keys()


def save_design(design: Design, path: PathLike) -> None:
    """
    Write a design as JSON, atomically, never replacing anything but an earlier design.

    The folder must exist; see :mod:`resilient_mas_ros.core.safe_files` for the rules.
    :raises UnsafePathError: ``path`` is a device, FIFO, directory, symlink or foreign file.
    """
    write_json_file(path, design.to_dict(), _is_design_dict, what='gains file')


def load_design(path: PathLike) -> Design:
    """Read a design written by :func:`save_design` (regular files only)."""
    try:
        return Design.from_dict(read_json_file(path, what='gains file'))
    except UnsafePathError:
        raise
    except (OSError, ValueError, TypeError, KeyError) as exc:
        raise DesignError(f'cannot read gains file {path}: {exc}') from None
