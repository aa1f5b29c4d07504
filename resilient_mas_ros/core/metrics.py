"""Performance index of the paper (section 5) and tracking-error statistics."""
import numpy as np


def performance_index(x, x0, components):
    """``Index(t) = sum_i sum_{c in components} |x_i,c(t) - x_0,c(t)|`` on true states.

    Parameters
    ----------
    x : array (N, T, n)
        Follower true states.
    x0 : array (T, n)
        Leader states.
    components : sequence of int

    Returns
    -------
    ndarray (T,)
    """
    comps = list(components)
    return np.abs(x[:, :, comps] - x0[None, :, comps]).sum(axis=(0, 2))


def index_statistics(t, index):
    """Summary of an index time series; ``last third`` is ``t >= 2 t_end / 3``."""
    t = np.asarray(t)
    index = np.asarray(index)
    last = t >= (2.0 / 3.0) * t[-1] - 1e-12
    return {
        'index_mean_last_third': float(np.mean(index[last])),
        'index_max_last_third': float(np.max(index[last])),
        'index_final': float(index[-1]),
        'index_mean': float(np.mean(index)),
        'index_max': float(np.max(index)),
        'index_initial': float(index[0]),
    }


def tracking_statistics(t, x, x0, components):
    """Per-agent tracking error ``|x_i,c - x_0,c|`` over the last third and at the end.

    Returns a list (one dict per follower) with ``rms_last_third`` and ``final`` per component.
    """
    t = np.asarray(t)
    last = t >= (2.0 / 3.0) * t[-1] - 1e-12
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
