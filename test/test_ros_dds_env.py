# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The DDS environment of the package's processes: local discovery and the Fast DDS profile.

The profile is checked as Fast DDS reads it: a real rclpy process loads it without a parser
error, and the same process loading broken copies reports them (so the check can fail). The
writers' heartbeat period is checked by what it does: the time a reliable stream takes to
repair the samples a lagging reader's transport dropped (``repair_probe.py``).
"""

from pathlib import Path
import random
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from mtc_planner.ros import dds_env

NS = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
# A node that joins the graph and leaves: enough for Fast DDS to load its default profiles.
NODE = ('import rclpy; rclpy.init(); n = rclpy.create_node("profile_check"); '
        'n.destroy_node(); rclpy.shutdown()')


def _bare_env():
    """Return os.environ without a Fast DDS profile (the test session sets one)."""
    import os
    return {k: v for k, v in os.environ.items() if k != dds_env.PROFILE_VARIABLE}


def test_local_env_stays_on_this_machine_and_uses_the_profile():
    env = dds_env.local_ros_env(base={'ROS_LOCALHOST_ONLY': '1'}, rng=random.Random(3))
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert 'ROS_LOCALHOST_ONLY' not in env
    assert 1 <= int(env['ROS_DOMAIN_ID']) <= 100
    assert env[dds_env.PROFILE_VARIABLE] == str(dds_env.FASTDDS_PROFILE)
    # A profile and a domain of the user's own are kept.
    own = dds_env.local_ros_env(base={dds_env.PROFILE_VARIABLE: '/etc/mine.xml',
                                      'ROS_DOMAIN_ID': '42'})
    assert own[dds_env.PROFILE_VARIABLE] == '/etc/mine.xml' and own['ROS_DOMAIN_ID'] == '42'
    with pytest.raises(ValueError, match='domain_id'):
        dds_env.local_ros_env(base={}, domain_id=0)
    environ = {}
    assert dds_env.use_project_profile(environ) == str(dds_env.FASTDDS_PROFILE)
    assert environ == {dds_env.PROFILE_VARIABLE: str(dds_env.FASTDDS_PROFILE)}


def _duration_ns(element):
    return int(element.find('f:sec', NS).text) * 10**9 + int(element.find('f:nanosec', NS).text)


def test_profile_sets_the_announcement_and_heartbeat_periods_only():
    root = ET.parse(dds_env.FASTDDS_PROFILE).getroot()
    participant = root.find('f:participant', NS)
    assert participant.get('is_default_profile') == 'true'
    lease = participant.find('f:rtps/f:builtin/f:discovery_config/f:leaseAnnouncement', NS)
    assert _duration_ns(lease) == 250_000_000
    writer = root.find('f:data_writer', NS)
    assert writer.get('is_default_profile') == 'true'
    assert _duration_ns(writer.find('f:times/f:heartbeatPeriod', NS)) == 100_000_000
    assert [child.tag.split('}')[1] for child in root] == ['participant', 'data_writer']
    assert [child.tag.split('}')[1] for child in writer] == ['times']


def _node_output(env):
    """Run NODE; return its stdout and stderr (Fast DDS logs to stdout)."""
    proc = subprocess.run([sys.executable, '-c', NODE], env=env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout + proc.stderr


@pytest.mark.ros
def test_fast_dds_loads_the_profile_without_error(tmp_path):
    env = dds_env.local_ros_env(base=_bare_env())
    assert 'XMLPARSER' not in _node_output(env)
    # The control: an unknown element is reported (Fast DDS validates the file it loads).
    broken = tmp_path / 'broken.xml'
    broken.write_text(dds_env.FASTDDS_PROFILE.read_text().replace(
        'leaseAnnouncement>', 'leaseAnnouncementTypo>'))
    env[dds_env.PROFILE_VARIABLE] = str(broken)
    assert "Invalid element found into 'discoverySettingsType'" in _node_output(env)


def test_profile_is_installed_with_the_package():
    from importlib.resources import files

    assert files('mtc_planner.ros').joinpath('fastdds_profile.xml').is_file()
    setup = (dds_env.FASTDDS_PROFILE.parents[2] / 'setup.py').read_text()
    assert "package_data={'mtc_planner.ros': ['fastdds_profile.xml']}" in setup


def _repair_time(env):
    """Run repair_probe.py with 1,000 samples; return its repair time, s."""
    probe = Path(__file__).with_name('repair_probe.py')
    proc = subprocess.run([sys.executable, str(probe), '1000'], env=env, capture_output=True,
                          text=True, timeout=90)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return float(proc.stdout.split()[-1])


@pytest.mark.ros
def test_lost_samples_are_repaired_at_the_profiles_heartbeat_period(tmp_path):
    # Measured on this machine: 0.15 to 0.36 s with the profile's 0.1 s period; 3.0 or
    # 6.0 s with Fast DDS's 3 s (the writer's heartbeat timer runs from its burst, so a
    # repair comes at least about 2.95 s after the reader goes on). Bounds between both.
    env = dds_env.local_ros_env(base=_bare_env())
    repaired = _repair_time(env)
    assert repaired < 1.5
    # The control: the same profile without the data_writer element, Fast DDS's 3 s.
    ET.register_namespace('', NS['f'])
    root = ET.parse(dds_env.FASTDDS_PROFILE).getroot()
    root.remove(root.find('f:data_writer', NS))
    default = tmp_path / 'participant_only.xml'
    ET.ElementTree(root).write(default)
    env[dds_env.PROFILE_VARIABLE] = str(default)
    assert _repair_time(env) > 2.0 > repaired
