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
Paper-style figures (Figs. 2-7): y_i,1 and y_i,2 against the leader, and the index.

Works on any object with the :class:`~resilient_mas_ros.core.simulator.SimResult` fields
``t, x0, x, index, protocol`` (simulator results and series read back from recordings).
"""
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402


def plot_run(result, state_names, components, path, standard=None, title=''):
    """
    Write one PNG: a panel per index component plus the index panel.

    :param result: proposed protocol's series.
    :param state_names: component names of the plant state.
    :param components: indices of the components shown (the index components).
    :param path: output PNG path.
    :param standard: optional series of the standard protocol (5) under the same faults.
    """
    comps = list(components)
    fig, axes = plt.subplots(len(comps) + 1, 1, figsize=(8, 2.6 * (len(comps) + 1)),
                             sharex=True)
    N = result.x.shape[0]
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    for ax, c in zip(axes, comps):
        ax.plot(result.t, result.x0[:, c], 'k--', lw=2, label=f'leader {state_names[c]}')
        for i in range(N):
            ax.plot(result.t, result.x[i, :, c], color=colors[(i + 1) % len(colors)], lw=1,
                    label=f'follower {i + 1}')
        ax.set_ylabel(state_names[c])
        ax.grid(alpha=0.3)
        ax.legend(loc='upper right', fontsize=7, ncol=N + 1)
        ax.set_title(f'{state_names[c]}: followers vs leader ({result.protocol})', fontsize=9)
    ax = axes[-1]
    ax.plot(result.t, result.index, color='tab:blue', lw=1.5, label=result.protocol)
    if standard is not None:
        ax.plot(standard.t, standard.index, color='tab:red', lw=1.2, label='standard (5)')
    ax.set_ylabel('Index')
    ax.set_xlabel('t [s]')
    ax.grid(alpha=0.3)
    ax.legend(loc='upper left', fontsize=8)
    ax.set_title('performance index  sum_i |y_i - y_0|', fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def _save(fig, path):
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_estimates(run, path, truth):
    """
    Fault estimates against the true applied faults, one panel per estimate, all agents.

    :param run: a recorded run (``estimates``, ``t``, ``state_names``, ``protocol``).
    :param path: output PNG path.
    :param truth: ``{label: (name, signal (N, T, n))}``, the true fault of each estimate that
        has one (``recording.analysis.estimate_truths``); drawn dashed.
    """
    labels = list(run.estimates)
    fig, axes = plt.subplots(len(labels), 1, figsize=(8, 2.8 * len(labels)), squeeze=False,
                             sharex=True)
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    for ax, lb in zip(axes[:, 0], labels):
        est = run.estimates[lb]
        for i in range(est.shape[0]):
            col = colors[(i + 1) % len(colors)]
            ax.plot(run.t, est[i, :, 0], color=col, lw=1, label=f'{lb} follower {i + 1}')
            if lb in truth:
                ax.plot(run.t, truth[lb][1][i, :, 0], color=col, lw=1, ls='--',
                        label=f'true {truth[lb][0]} {i + 1}')
        ax.set_ylabel(f'{lb}[{run.state_names[0]}]')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=4, loc='upper left')
    axes[-1, 0].set_xlabel('t [s]')
    fig.suptitle(f'{run.protocol}: fault estimates (solid) vs true faults (dashed), component '
                 f'{run.state_names[0]}', fontsize=9)
    return _save(fig, path)
