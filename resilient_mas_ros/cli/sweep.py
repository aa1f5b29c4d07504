"""``resilient-mas sweep``: parameter studies (the work is in :mod:`resilient_mas_ros.study`)."""
from ..study import cmd_sweep, register_sweep


def register(sub):
    """Add the ``sweep`` subcommand."""
    register_sweep(sub)


__all__ = ['cmd_sweep', 'register']
