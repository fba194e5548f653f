# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""Schema text and type hashes: built from the installed interface files, as rosbag2 does."""

import importlib
import re
import sys
from pathlib import Path

from mcap_ros2._dynamic import generate_dynamic
import pytest
from rclpy.serialization import serialize_message

from mtc_planner.bag import schema

SEPARATOR = '\n' + '=' * 80 + '\n'
TYPES = [
    'std_msgs/msg/String',
    'geometry_msgs/msg/PoseStamped',
    'geometry_msgs/msg/PointStamped',
    'sensor_msgs/msg/JointState',
    'sensor_msgs/msg/CameraInfo',
    'trajectory_msgs/msg/JointTrajectory',
    'visualization_msgs/msg/MarkerArray',
    'rcl_interfaces/msg/ParameterEvent',
    'rosgraph_msgs/msg/Clock',
    'mtc_planner_msgs/msg/PlanResult',
    'mtc_planner_msgs/msg/IlcIteration',
    'mtc_planner_msgs/msg/RecorderStatus',
]
_NESTED = re.compile(r'([a-z][a-z0-9_]*/[A-Z][A-Za-z0-9]*)')


def _installed_msg(full_name):
    package, namespace, name = full_name.split('/')
    return (Path(sys.prefix) / 'share' / package / namespace / f'{name}.msg').read_text()


def _python_class(full_name):
    package, namespace, name = full_name.split('/')
    return getattr(importlib.import_module(f'{package}.{namespace}'), name)


def _closure(full_name):
    """Return the nested types of a message, transitively, from the generated Python class."""
    found = set()
    pending = [full_name]
    while pending:
        fields = _python_class(pending.pop()).get_fields_and_field_types()
        for field_type in fields.values():
            for nested in _NESTED.findall(field_type):
                if nested not in found:
                    found.add(nested)
                    package, name = nested.split('/')
                    pending.append(f'{package}/msg/{name}')
    return found


def _sections(text):
    """Split a ros2msg definition into the root text and {dependency: text}, in order."""
    root, *rest = text.split(SEPARATOR)
    dependencies = {}
    for section in rest:
        header, _, body = section.partition('\n')
        assert header.startswith('MSG: '), header
        name = header[len('MSG: '):]
        assert name not in dependencies, f'{name} appears twice'
        dependencies[name] = body
    return root, dependencies


@pytest.mark.parametrize('type_name', TYPES)
def test_definition_is_the_installed_msg_files(type_name):
    root, dependencies = _sections(schema.message_definition(type_name))
    assert root == _installed_msg(type_name)
    assert set(dependencies) == _closure(type_name)
    for name, body in dependencies.items():
        package, short = name.split('/')
        assert body == _installed_msg(f'{package}/msg/{short}'), name


def test_dependency_order_is_rosbag2s():
    # rosbag2 (LocalMessageDefinitionSource): depth first, the dependencies of each type in
    # sorted order, each type once.
    _, dependencies = _sections(schema.message_definition('geometry_msgs/msg/PoseStamped'))
    assert list(dependencies) == ['geometry_msgs/Pose', 'geometry_msgs/Point',
                                  'geometry_msgs/Quaternion', 'std_msgs/Header',
                                  'builtin_interfaces/Time']


@pytest.mark.parametrize('type_name', TYPES)
def test_mcap_ros2_decodes_with_the_definition(type_name):
    message = _python_class(type_name)()
    decoders = generate_dynamic(type_name, schema.message_definition(type_name))
    decoded = decoders[type_name](serialize_message(message))
    for field in message.get_fields_and_field_types():
        assert hasattr(decoded, field)


def test_short_and_full_names_give_the_same_definition():
    assert schema.message_definition('std_msgs/Header') == \
        schema.message_definition('std_msgs/msg/Header')
    assert schema.normalize_type_name('std_msgs/Header') == 'std_msgs/msg/Header'


@pytest.mark.parametrize('bad', ['String', 'std_msgs/msg/String/x', '1pkg/Type', ''])
def test_bad_type_names_are_rejected(bad):
    with pytest.raises(ValueError, match='type_name'):
        schema.normalize_type_name(bad)


def test_missing_type_is_reported():
    with pytest.raises(schema.InterfaceNotFoundError, match='no_such_msgs'):
        schema.message_definition('no_such_msgs/msg/Thing')
    with pytest.raises(schema.InterfaceNotFoundError):
        schema.type_hash('std_msgs/msg/NoSuchType')


def test_type_hash_matches_the_one_rclpy_advertises(rclpy_context):
    import rclpy
    node = rclpy.create_node('type_hash_probe', context=rclpy_context)
    try:
        for index, type_name in enumerate(TYPES):
            node.create_publisher(_python_class(type_name), f'probe_{index}', 1)
            [info] = node.get_publishers_info_by_topic(f'/probe_{index}')
            assert schema.type_hash(type_name) == str(info.topic_type_hash), type_name
    finally:
        node.destroy_node()


def test_derived_action_type_is_written_from_its_type_description():
    type_name = 'mtc_planner_msgs/action/PlanMovement_FeedbackMessage'
    root, dependencies = _sections(schema.message_definition(type_name))
    fields = [line.split() for line in root.splitlines() if line and not line.startswith('#')]
    assert fields == [['unique_identifier_msgs/UUID', 'goal_id'],
                      ['mtc_planner_msgs/PlanMovement_Feedback', 'feedback']]
    assert set(dependencies) == {'unique_identifier_msgs/UUID',
                                 'mtc_planner_msgs/PlanMovement_Feedback'}
    feedback = [line.split() for line in
                dependencies['mtc_planner_msgs/PlanMovement_Feedback'].splitlines()
                if line and not line.startswith('#')]
    from mtc_planner_msgs.action import PlanMovement
    assert feedback == [[kind.replace('double', 'float64'), name] for name, kind in
                        PlanMovement.Feedback.get_fields_and_field_types().items()]
    assert schema.type_hash(type_name).startswith('RIHS01_')


def test_service_event_lists_bounded_request_and_response():
    root, _ = _sections(schema.message_definition('std_srvs/srv/SetBool_Event'))
    assert [line for line in root.splitlines() if not line.startswith('#')] == [
        'service_msgs/ServiceEventInfo info', 'std_srvs/SetBool_Request[<=1] request',
        'std_srvs/SetBool_Response[<=1] response']


def test_ament_prefix_path_is_searched(tmp_path, monkeypatch):
    share = tmp_path / 'share' / 'probe_msgs' / 'msg'
    share.mkdir(parents=True)
    (share / 'Sample.msg').write_text('std_msgs/Header header\nfloat64[3] value  # m\n')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    root, dependencies = _sections(schema.message_definition('probe_msgs/msg/Sample'))
    assert root == 'std_msgs/Header header\nfloat64[3] value  # m\n'
    assert list(dependencies) == ['std_msgs/Header', 'builtin_interfaces/Time']
    assert schema.interface_prefixes()[0] == tmp_path
