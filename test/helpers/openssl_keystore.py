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
Make an SROS2 keystore with openssl alone.

Make an SROS2 keystore with openssl alone (the layout ``ros2 security create_keystore`` and
``create_enclave`` write), for tests where sros2 is not installed.

Usage: openssl_keystore.py KEYSTORE ENCLAVE [ENCLAVE ...]  (enclaves like /resilient_mas/leader)

One self-signed CA (prime256v1) serves as identity and permissions CA, as sros2 does by
default; governance and each enclave's permissions (allow everything, on every domain) are
S/MIME-signed with it.
"""
from pathlib import Path
import subprocess
import sys

GOVERNANCE = """<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>false</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
"""

PERMISSIONS = """<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="{enclave}">
      <subject_name>CN={enclave}</subject_name>
      <validity><not_before>2020-01-01T00:00:00</not_before><not_after>2100-01-01T00:00:00</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>230</max></id_range></domains>
        <publish><topics><topic>*</topic></topics></publish>
        <subscribe><topics><topic>*</topic></topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
"""


def _ssl(*args, cwd=None):
    subprocess.run(['openssl', *args], check=True, cwd=cwd, capture_output=True)


def _sign(path, ca):
    _ssl('smime', '-sign', '-text', '-in', str(path), '-out', str(path.with_suffix('.p7s')),
         '-signer', str(ca / 'public' / 'ca.cert.pem'), '-inkey',
         str(ca / 'private' / 'ca.key.pem'))


def make_keystore(ks, enclaves):
    """Write keystore ``ks`` with the given enclaves; returns its path."""
    ks = Path(ks)
    pub, priv, enc = ks / 'public', ks / 'private', ks / 'enclaves'
    for d in (pub, priv, enc):
        d.mkdir(parents=True, exist_ok=True)
    _ssl('ecparam', '-name', 'prime256v1', '-genkey', '-noout', '-out', str(priv / 'ca.key.pem'))
    _ssl('req', '-x509', '-new', '-key', str(priv / 'ca.key.pem'), '-out',
         str(pub / 'ca.cert.pem'), '-days', '3650', '-subj', '/CN=resilient_mas_ca')
    for name in ('identity_ca', 'permissions_ca'):
        (pub / f'{name}.cert.pem').symlink_to('ca.cert.pem')
        (priv / f'{name}.key.pem').symlink_to('ca.key.pem')
    (enc / 'governance.xml').write_text(GOVERNANCE)
    _sign(enc / 'governance.xml', ks)
    for name in enclaves:
        d = enc / name.strip('/')
        d.mkdir(parents=True, exist_ok=True)
        for f in ('identity_ca.cert.pem', 'permissions_ca.cert.pem'):
            (d / f).write_bytes((pub / 'ca.cert.pem').read_bytes())
        (d / 'governance.p7s').write_bytes((enc / 'governance.p7s').read_bytes())
        _ssl('ecparam', '-name', 'prime256v1', '-genkey', '-noout', '-out', str(d / 'key.pem'))
        _ssl('req', '-new', '-key', str(d / 'key.pem'), '-out', str(d / 'req.pem'), '-subj',
             '/CN=' + name.replace('/', '\\/'))
        _ssl('x509', '-req', '-in', str(d / 'req.pem'), '-CA', str(pub / 'ca.cert.pem'),
             '-CAkey', str(priv / 'ca.key.pem'), '-CAcreateserial', '-out', str(d / 'cert.pem'),
             '-days', '3650')
        (d / 'req.pem').unlink()
        (d / 'permissions.xml').write_text(PERMISSIONS.format(enclave=name))
        _sign(d / 'permissions.xml', ks)
    return ks


if __name__ == '__main__':
    make_keystore(sys.argv[1], sys.argv[2:])
