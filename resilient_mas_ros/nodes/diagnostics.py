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
Publishing a node's status on /diagnostics (diagnostic_msgs/DiagnosticArray), for any node.

::

    diag = Diagnostics(node)                       # one per node
    diag.error('intruders', 'second publisher on /leader/state', topic='/leader/state',
               publishers='/leader, /stranger')
    diag.ok('intruders', 'no unexpected publishers')

Each *name* (a check of the node, e.g. ``intruders``, ``fault channel``) keeps its latest
status; a status is published at once when it changes and every node's statuses are published
again every ``period`` s (as diagnostic_updater does, so a monitor that starts late sees them).
The status name is ``<node fully qualified name>: <name>``; values are strings.
"""
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from . import qos
from .stepping import watchdog_timer
from .. import topics

LEVELS = {'ok': DiagnosticStatus.OK, 'warn': DiagnosticStatus.WARN,
          'error': DiagnosticStatus.ERROR, 'stale': DiagnosticStatus.STALE}


class Diagnostics:
    """
    The node's diagnostic statuses and their publisher.

    :param node: the rclpy node.
    :param period: seconds between republications of every status (steady clock).
    """

    def __init__(self, node, period=1.0):
        self.node = node
        self._pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS,
                                          qos.DIAGNOSTICS_QOS)
        self._status = {}
        self._timer = watchdog_timer(node, period, self.publish)

    def set(self, level, name, message, **values):  # public API name  # noqa: A003
        """
        Set the status ``name``; publishes at once when level, message or values changed.

        :param level: ``'ok'``, ``'warn'``, ``'error'`` or ``'stale'``.
        :param name: the check's name within the node.
        :param message: one line for a human.
        :param values: key-values (shown as strings).
        """
        st = DiagnosticStatus(level=LEVELS[level], name=f'{self.node.get_fully_qualified_name()}'
                              f': {name}', message=str(message),
                              hardware_id=self.node.get_fully_qualified_name(),
                              values=[KeyValue(key=str(k), value=str(v))
                                      for k, v in values.items()])
        old = self._status.get(name)
        self._status[name] = st
        if old is None or (old.level, old.message, old.values) != \
                (st.level, st.message, st.values):
            self.publish()

    def ok(self, name, message, **values):
        """``set('ok', ...)``."""
        self.set('ok', name, message, **values)

    def warn(self, name, message, **values):
        """``set('warn', ...)``."""
        self.set('warn', name, message, **values)

    def error(self, name, message, **values):
        """``set('error', ...)``."""
        self.set('error', name, message, **values)

    def publish(self):
        """Publish every status now (nothing when there is none yet)."""
        if not self._status:
            return
        arr = DiagnosticArray(status=list(self._status.values()))
        arr.header.stamp = self.node.get_clock().now().to_msg()
        self._pub.publish(arr)
