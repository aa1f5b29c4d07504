"""A run node's side of the fault channel: its ``strict`` / ``fault_key`` parameters, its
/diagnostics publisher and its intruder check (used by leader, followers, monitor, injector)."""
from rcl_interfaces.msg import ParameterDescriptor

from ..core.fault_auth import load_key
from .diagnostics import Diagnostics
from .graph_watch import GraphWatch
from .node_support import fail_run


def declare_channel_parameters(node, key=True):
    """Declare ``strict`` (stop on an intruder) and, with ``key``, ``fault_key`` (path of the
    shared key of signed fault commands and fault sets, '' = none); returns them as a dict
    with the loaded key (bytes or None) under ``key``.

    :raises KeyFileError: a key file that is missing, too short or readable by others.
    """
    node.declare_parameter('strict', False, ParameterDescriptor(
        description='stop with an error when another node publishes on a topic this node '
        'reads', read_only=True))
    p = {'strict': bool(node.get_parameter('strict').value), 'key': None}
    if key:
        node.declare_parameter('fault_key', '', ParameterDescriptor(
            description="shared key file of signed fault commands and fault sets ('' = none, "
            'the channel is open)', read_only=True))
        path = node.get_parameter('fault_key').value
        p['fault_key'] = path
        if path:
            p['key'] = load_key(path)
    return p


def channel_checks(node, strict):
    """The node's /diagnostics publisher and its intruder check; returns ``(diag, watch)``."""
    diag = Diagnostics(node)
    watch = GraphWatch(node, diag, strict=strict, on_strict=lambda m: fail_run(node, m))
    return diag, watch
