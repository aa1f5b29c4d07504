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
Performance index of the paper (section 5), its statistics and the ratio to the standard run.

The one home of: the index formula (:func:`performance_index` for a series,
:func:`index_sample` for one step, as the live monitor scores it), the "last third" window
(:func:`last_third`) and the ratio proposed / standard (:func:`ratio_to_standard`).
"""
from __future__ import annotations

from typing import Any, Dict, List, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

#: the scored window of a run is t >= LAST_THIRD_FROM * t_end (the paper's steady state)
LAST_THIRD_FROM = 2.0 / 3.0
#: the statistic the ratio to the standard protocol compares
RATIO_KEY = 'index_mean_last_third'


def performance_index(x: np.ndarray, x0: np.ndarray, components: Sequence[int]) -> np.ndarray:
    """
    ``Index(t) = sum_i sum_{c in components} |x_i,c(t) - x_0,c(t)|`` on true states.

    Parameters
    ----------
    x : array (N, T, n)
        Follower true states.
    x0 : array (T, n)
        Leader states.
    components : sequence of int
        The state components the index sums.

    Returns
    -------
    ndarray (T,)

    """
    comps = list(components)
    return np.abs(x[:, :, comps] - x0[None, :, comps]).sum(axis=(0, 2))


def index_sample(xs: np.ndarray, x0: np.ndarray, components: Sequence[int]) -> float:
    """Return the index at one step: ``xs`` (N, n) follower states, ``x0`` (n,) the leader's."""
    return _index_of_errors(_errors_sample(xs, x0, components))


def _errors_sample(xs: np.ndarray, x0: np.ndarray, components: Sequence[int]) -> np.ndarray:
    comps = list(components)
    return xs[:, comps] - x0[comps]


def _index_of_errors(err: np.ndarray) -> float:
    return float(np.abs(err).sum())


def tracking_error(x: Sequence[float], x0: Sequence[float]) -> float:
    """Return ``|x_i - x_0|`` (Euclidean) of one follower's state against the leader's."""
    return float(np.linalg.norm(np.asarray(x, dtype=float) - np.asarray(x0, dtype=float)))


def last_third(t: ArrayLike) -> np.ndarray:
    """Boolean mask of the samples of ``t`` in the last third of the run (``t >= 2 t_end / 3``)."""
    t = np.asarray(t)
    return t >= LAST_THIRD_FROM * t[-1] - 1e-12


def ratio_to_standard(proposed: Mapping[str, float], standard: Mapping[str, float],
                      key: str = RATIO_KEY) -> float:
    """
    Return the ratio of two statistics dicts, proposed to standard.

    ``proposed[key] / standard[key]`` of two statistics dicts (index mean over the last third by
    default): below 1 means the proposed protocol tracks better.
    """
    return proposed[key] / standard[key]


def index_statistics(t: ArrayLike, index: ArrayLike) -> Dict[str, Any]:
    """Summary of an index time series; ``last third`` is ``t >= 2 t_end / 3``."""
    index = np.asarray(index)
    last = last_third(t)
    return {
        'index_mean_last_third': float(np.mean(index[last])),
        'index_max_last_third': float(np.max(index[last])),
        'index_final': float(index[-1]),
        'index_mean': float(np.mean(index)),
        'index_max': float(np.max(index)),
        'index_initial': float(index[0]),
    }


def tracking_statistics(t: ArrayLike, x: np.ndarray, x0: np.ndarray,
                        components: Sequence[int]) -> List[dict]:
    """
    Per-agent tracking error ``|x_i,c - x_0,c|`` over the last third and at the end.

    Returns a list (one dict per follower) with ``rms_last_third`` and ``final`` per component.
    """
    last = last_third(t)
    comps = list(components)
    out = []
    for i in range(x.shape[0]):
        err = x[i][:, comps] - x0[:, comps]
        out.append({
            'agent': i + 1,
            'rms_last_third': np.sqrt(np.mean(err[last] ** 2, axis=0)).tolist(),
            'final_abs': np.abs(err[-1]).tolist(),
        })
    return out


class RunningIndexStatistics:
    """
    Running index and tracking statistics in constant memory.

    The statistics of :func:`index_statistics` and :func:`tracking_statistics`, one step at a time
    in constant memory (a live monitor over a long run must not keep the series).

    The last third is fixed in advance from the run's expected end ``t_end`` (a run that ends
    early, e.g. on a timeout, is scored over the samples it had in that window). Sums are
    sequential, so means agree with the batch functions to rounding (~1e-15 relative).

    :param t_end: expected scenario time of the last sample, s.
    :param num_followers: N.  :param components: index components.
    """

    def __init__(self, t_end: float, num_followers: int, components: Sequence[int]) -> None:
        self.threshold = LAST_THIRD_FROM * t_end - 1e-12
        self.comps = list(components)
        self.count = 0
        self.count_last = 0
        self.sum = 0.0
        self.sum_last = 0.0
        self.max = -np.inf
        self.max_last = -np.inf
        self.initial = 0.0
        self.final = 0.0
        self.sq_err_last = np.zeros((num_followers, len(self.comps)))
        self.final_abs = np.zeros((num_followers, len(self.comps)))

    def add(self, t: float, xs: np.ndarray, x0: np.ndarray) -> float:
        """Score one step (``xs`` (N, n), ``x0`` (n,)); returns its index."""
        err = _errors_sample(xs, x0, self.comps)
        index = _index_of_errors(err)
        if self.count == 0:
            self.initial = index
        self.final = index
        self.count += 1
        self.sum += index
        self.max = max(self.max, index)
        if t >= self.threshold:
            self.count_last += 1
            self.sum_last += index
            self.max_last = max(self.max_last, index)
            self.sq_err_last += err ** 2
        self.final_abs = np.abs(err)
        return index

    def follower_terms(self) -> List[float]:
        """Each follower's term of the last step's index, ``sum_c |x_i,c - x_0,c|`` (N values)."""
        return self.final_abs.sum(axis=1).tolist()

    def statistics(self) -> Dict[str, float]:
        """As :func:`index_statistics` (empty before the first sample)."""
        if not self.count:
            return {}
        out = {'index_final': self.final, 'index_mean': self.sum / self.count,
               'index_max': self.max, 'index_initial': self.initial}
        if self.count_last:
            out['index_mean_last_third'] = self.sum_last / self.count_last
            out['index_max_last_third'] = self.max_last
        return out

    def tracking(self) -> List[dict]:
        """As :func:`tracking_statistics`."""
        n = max(self.count_last, 1)
        return [{'agent': i + 1, 'rms_last_third': np.sqrt(self.sq_err_last[i] / n).tolist(),
                 'final_abs': self.final_abs[i].tolist()} for i in range(len(self.final_abs))]
