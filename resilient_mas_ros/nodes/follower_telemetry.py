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
A follower's telemetry: what it publishes besides its shared vector, at the telemetry rate.

Its measured state (whose stamp also tells the leader its lockstep progress), its commanded and
applied inputs, and with publish_eval the evaluation topics a real robot would not have: its
true state, the faults applied and its fault estimates. Each stream reuses one message object
(:class:`.messages.JointStateBuffer`) and publishes a sample only when a subscription is
matched (:func:`.messages.is_read`).
"""
import numpy as np
from sensor_msgs.msg import JointState

from . import messages
from . import qos
from .. import topics


class FollowerTelemetry:
    """The telemetry streams of one follower node (plant state and input names)."""

    def __init__(self, node, names, inames, est_names, fault_names, publish_eval):
        q = qos.STATE_QOS
        self.n = len(names)
        self.pub_meas = node.create_publisher(JointState, topics.MEASURED_STATE, q)
        self.pub_u = node.create_publisher(JointState, topics.INPUT_COMMANDED, q)
        self.pub_ubar = node.create_publisher(JointState, topics.INPUT_APPLIED, q)
        # signed with the run's key (the leader reads the measured state as lockstep progress,
        # the monitor scores the ground truth): every stream alike
        self.msg_meas = messages.signed_buffer(node, self.pub_meas, names)
        self.msg_u = messages.signed_buffer(node, self.pub_u, inames)
        self.msg_ubar = messages.signed_buffer(node, self.pub_ubar, inames)
        self.evaluation = bool(publish_eval)
        self.has_estimates = bool(est_names)
        self.est_buf = np.empty(len(est_names))
        self.fault_buf = np.empty(len(fault_names))
        self.eval_publishers = []
        if self.evaluation:
            self.pub_gt = node.create_publisher(JointState, topics.EVAL_GROUND_TRUTH, q)
            self.pub_fault = node.create_publisher(JointState, topics.EVAL_FAULT, q)
            self.pub_est = node.create_publisher(JointState, topics.EVAL_ESTIMATES, q)
            self.eval_publishers = [self.pub_gt, self.pub_fault, self.pub_est]
            self.msg_gt = messages.signed_buffer(node, self.pub_gt, names)
            self.msg_est = messages.signed_buffer(node, self.pub_est, est_names)
            self.msg_fault = messages.signed_buffer(node, self.pub_fault, fault_names)

    def measured(self, stamp_ns, xbar, agent):
        """At a telemetry step: the measurement; the true state and the fault estimates."""
        if messages.is_read(self.pub_meas):
            self.pub_meas.publish(self.msg_meas.fill(xbar, stamp_ns))
        if not self.evaluation:
            return
        if messages.is_read(self.pub_gt):
            self.pub_gt.publish(self.msg_gt.fill(agent.plant.x, stamp_ns))
        if self.has_estimates and messages.is_read(self.pub_est):
            n = self.n
            for j, v in enumerate(agent.estimates().values()):
                self.est_buf[j * n:(j + 1) * n] = v
            self.pub_est.publish(self.msg_est.fill(self.est_buf, stamp_ns))

    def stepped(self, stamp_ns, u, ubar, delta_s, delta_a):
        """At a telemetry step: the commanded and applied inputs; the faults applied."""
        if messages.is_read(self.pub_u):
            self.pub_u.publish(self.msg_u.fill(u, stamp_ns))
        if messages.is_read(self.pub_ubar):
            self.pub_ubar.publish(self.msg_ubar.fill(ubar, stamp_ns))
        if self.evaluation and messages.is_read(self.pub_fault):
            self.fault_buf[:self.n] = delta_s
            self.fault_buf[self.n:] = delta_a
            self.pub_fault.publish(self.msg_fault.fill(self.fault_buf, stamp_ns))
