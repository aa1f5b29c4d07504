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
SROS2 pass-through: keystore, enclaves per node, a secured exchange.

SROS2 pass-through: a keystore made with openssl, scripts that hand ROS_SECURITY_* and an enclave
per node to the nodes, and a secured exchange where the middleware has security.
"""
import shutil
import subprocess
import sys

import pytest

from ros_procs import ROOT

sys.path.insert(0, str(ROOT / 'test' / 'helpers'))

pytestmark = [pytest.mark.ros,
              pytest.mark.skipif(shutil.which('openssl') is None,
                                 reason='openssl is not installed: no keystore can be made')]

ENCLAVES = ['/resilient_mas/leader', '/resilient_mas/follower_1', '/resilient_mas/probe_talker',
            '/resilient_mas/probe_listener']
SECURE = {'ROS_SECURITY_ENABLE': 'true', 'ROS_SECURITY_STRATEGY': 'Enforce'}

_PROBE = """
import sys, time, rclpy
from std_msgs.msg import String
rclpy.init(args=['probe', '--ros-args', '--enclave', sys.argv[1]])
node = rclpy.create_node(sys.argv[2])
print('created', flush=True)
if sys.argv[2] == 'talker':
    pub = node.create_publisher(String, '/sros2_probe', 10)
    end = time.monotonic() + float(sys.argv[3])
    while time.monotonic() < end:
        pub.publish(String(data='secret'))
        rclpy.spin_once(node, timeout_sec=0.1)
elif sys.argv[2] == 'listener':
    got = []
    node.create_subscription(String, '/sros2_probe', lambda m: got.append(m.data), 10)
    end = time.monotonic() + float(sys.argv[3])
    while time.monotonic() < end and not got:
        rclpy.spin_once(node, timeout_sec=0.1)
    print('received', got[:1], flush=True)
"""


@pytest.fixture(scope='module')
def keystore(tmp_path_factory):
    from openssl_keystore import make_keystore

    ks = make_keystore(tmp_path_factory.mktemp('sros2') / 'keystore', ENCLAVES)
    for f in ('public/ca.cert.pem', 'public/identity_ca.cert.pem',
              'public/permissions_ca.cert.pem', 'private/ca.key.pem', 'enclaves/governance.p7s'):
        assert (ks / f).is_file(), f
    for e in ENCLAVES:
        d = ks / 'enclaves' / e.strip('/')
        for f in ('cert.pem', 'key.pem', 'identity_ca.cert.pem', 'permissions_ca.cert.pem',
                  'governance.p7s', 'permissions.xml', 'permissions.p7s'):
            assert (d / f).is_file(), (e, f)
        # the certificate is the enclave's, signed by the keystore CA
        subprocess.run(['openssl', 'verify', '-CAfile', str(ks / 'public/ca.cert.pem'),
                        str(d / 'cert.pem')], check=True, capture_output=True)
        subj = subprocess.run(['openssl', 'x509', '-in', str(d / 'cert.pem'), '-noout',
                               '-subject'], check=True, capture_output=True, text=True).stdout
        assert e in subj
    return ks


def test_scripts_pass_security_through_with_an_enclave_per_node(keystore, ros_env):
    """--keystore sets ROS_SECURITY_*; each script's node looks up its own enclave."""
    for argv, enclave in (([ROOT / 'scripts/leader.sh'], 'resilient_mas/leader'),
                          ([ROOT / 'scripts/follower.sh', '1'], 'resilient_mas/follower_1')):
        res = subprocess.run([str(a) for a in argv] + [
            str(ROOT / 'config/paper_theorem4.yaml'), '--keystore', str(keystore),
            '-p', 'start_timeout:=2.0'], env=ros_env, capture_output=True, text=True,
            timeout=60)
        out = res.stdout + res.stderr
        assert f'Found security directory: {keystore}/enclaves/{enclave}' in out, out[-2000:]
    # variables the caller set pass through unchanged (here: a permissive strategy)
    env = dict(ros_env, ROS_SECURITY_KEYSTORE=str(keystore), ROS_SECURITY_ENABLE='true',
               ROS_SECURITY_STRATEGY='Permissive')
    res = subprocess.run([str(ROOT / 'scripts/leader.sh'), str(ROOT / 'config/no_faults.yaml'),
                          '-p', 'start_timeout:=2.0'], env=env, capture_output=True, text=True,
                         timeout=60)
    assert 'Found security directory' in res.stdout + res.stderr


def _probe(ros_env, keystore, enclave, role, seconds):
    env = dict(ros_env, ROS_SECURITY_KEYSTORE=str(keystore), **SECURE)
    return subprocess.Popen([sys.executable, '-c', _PROBE, enclave, role, str(seconds)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_secured_nodes_talk_where_the_rmw_has_security(keystore, ros_env):
    """
    Skipped, with the middleware's own words, when the rmw has no security (as the PyPI Fast DDS).

    Detected by creating a secured node for real.
    """
    probe = _probe(ros_env, keystore, '/resilient_mas/probe_talker', 'none', 0)
    out, _ = probe.communicate(timeout=60)
    if probe.returncode != 0:
        line = next((ln for ln in out.splitlines() if 'security' in ln.lower()
                     and 'Found security directory' not in ln), out.strip()[-300:])
        pytest.skip(f'the middleware refuses a secured node: {line.strip()}')
    talker = _probe(ros_env, keystore, '/resilient_mas/probe_talker', 'talker', 30)
    listener = _probe(ros_env, keystore, '/resilient_mas/probe_listener', 'listener', 25)
    try:
        out, _ = listener.communicate(timeout=60)
        assert "received ['secret']" in out, out
        # a node without credentials hears nothing on the secured domain
        plain = subprocess.run([sys.executable, '-c', _PROBE, '/x', 'listener', '5'],
                               env=dict(ros_env), capture_output=True, text=True, timeout=60)
        assert 'received []' in plain.stdout, plain.stdout + plain.stderr
    finally:
        talker.kill()
        talker.wait()
