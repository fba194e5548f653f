# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Message definitions and type hashes of installed ROS 2 interfaces, without rclpy.

rosbag2's MCAP storage stores one schema per message type, encoded ``ros2msg``: the text of the
type's ``.msg`` file, then each dependency (depth first, each type once, dependencies of a type
in sorted order) after a line of 80 ``=`` and a line ``MSG: pkg/Type``. This module builds the
same text from the interface files installed in the ament prefixes (``AMENT_PREFIX_PATH``, and
the Python environment's own prefix, where the ROS wheels put ``share/<pkg>/msg/*.msg``).

Types that have no ``.msg`` file of their own (the request, response and event messages of a
service, the goal, result, feedback and protocol messages of an action) are written from the
type description that rosidl installs beside the interface (``share/<pkg>/<ns>/<Name>.json``), in
``.msg`` syntax without comments or constants, so that the file stays decodable by any reader.

The type hashes (``RIHS01_...``) come from those same ``.json`` files, which rosidl generates
with the ``type_hashes`` of the interface and of every type it references.
"""

import json
import os
import re
import sys
from functools import lru_cache
from pathlib import Path

__all__ = [
    'DEFINITION_SEPARATOR',
    'InterfaceNotFoundError',
    'interface_prefixes',
    'message_definition',
    'normalize_type_name',
    'type_hash',
]

#: The line that precedes every dependency in a ``ros2msg`` definition (without its newline).
DEFINITION_SEPARATOR = '=' * 80

# Field types in .msg text, as rosbag2's LocalMessageDefinitionSource matches them: the first word
# of a line, with an optional array suffix, followed by white space.
_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')

_PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
})

_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_NAME = re.compile(rf'^({_NAME})/(?:({_NAME})/)?({_NAME})$')

# type_description_interfaces/msg/FieldType: ids 1..22 are single values; adding 48, 96 or 144
# makes a fixed array, a bounded sequence or an unbounded sequence of that element type.
_FIELD_TYPE_NAMES = {
    2: 'int8', 3: 'uint8', 4: 'int16', 5: 'uint16', 6: 'int32', 7: 'uint32',
    8: 'int64', 9: 'uint64', 10: 'float32', 11: 'float64', 13: 'char', 14: 'wchar',
    15: 'bool', 16: 'byte', 17: 'string', 18: 'wstring',
    19: 'string', 20: 'wstring', 21: 'string', 22: 'wstring',
}
_FIELD_TYPE_NESTED = 1
_FIELD_TYPE_BOUNDED_STRINGS = (19, 20, 21, 22)
_FIELD_TYPE_GROUP = 48


class InterfaceNotFoundError(LookupError):
    """An interface type is not installed in any ament prefix."""


def interface_prefixes():
    """
    Return the install prefixes searched for interface files, in search order.

    Returns
    -------
    list of pathlib.Path
        The entries of ``AMENT_PREFIX_PATH``, then ``sys.prefix`` (the ROS wheels install
        ``share/<pkg>`` there), without duplicates.

    """
    prefixes = []
    for entry in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) + [sys.prefix]:
        if entry and Path(entry) not in prefixes:
            prefixes.append(Path(entry))
    return prefixes


def normalize_type_name(type_name):
    """
    Return a type name in the full ``pkg/ns/Type`` form.

    Parameters
    ----------
    type_name : str
        ``pkg/Type`` (namespace ``msg`` is implied) or ``pkg/ns/Type``.

    Returns
    -------
    str
        ``pkg/ns/Type``.

    Raises
    ------
    ValueError
        If `type_name` is not a valid interface type name.

    """
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise ValueError(f'type_name must look like pkg/msg/Type, got {type_name!r}')
    package, namespace, name = match.groups()
    return f'{package}/{namespace or "msg"}/{name}'


def _short_name(full_name):
    package, _, name = full_name.split('/')
    return f'{package}/{name}'


def _find_share_file(package, namespace, file_name):
    for prefix in interface_prefixes():
        candidate = prefix / 'share' / package / namespace / file_name
        if candidate.is_file():
            return candidate
    return None


@lru_cache(maxsize=None)
def _type_description_file(full_name):
    """
    Load the rosidl type description file that describes `full_name`.

    A message ``pkg/msg/T`` is described by ``T.json``; the derived types of a service or an
    action (``pkg/srv/S_Request``, ``pkg/action/A_SendGoal_Event``...) by the file of the
    interface they derive from, whose name is the part before the first underscore (interface
    names are CamelCase, without underscores).
    """
    package, namespace, name = full_name.split('/')
    path = _find_share_file(package, namespace, name.split('_')[0] + '.json')
    if path is None:
        raise InterfaceNotFoundError(
            f'no type description for {full_name} (share/{package}/{namespace}/'
            f'{name.split("_")[0]}.json) in {[str(p) for p in interface_prefixes()]}')
    return json.loads(path.read_text(encoding='utf-8'))


def type_hash(type_name):
    """
    Return the RIHS01 type hash of an installed interface type, as rosidl computed it.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type`` or ``pkg/Type``; derived service and action types are accepted too.

    Returns
    -------
    str
        ``RIHS01_`` followed by 64 hex digits, the value of ``topic_type_hash``.

    Raises
    ------
    InterfaceNotFoundError
        If the type is not installed.

    """
    full_name = normalize_type_name(type_name)
    for entry in _type_description_file(full_name)['type_hashes']:
        if entry['type_name'] == full_name:
            return entry['hash_string']
    raise InterfaceNotFoundError(f'no type hash for {full_name} in its type description')


def _described_type(full_name):
    description = _type_description_file(full_name)['type_description_msg']
    for candidate in [description['type_description']] + \
            description['referenced_type_descriptions']:
        if candidate['type_name'] == full_name:
            return candidate
    raise InterfaceNotFoundError(f'{full_name} is not in its type description')


def _field_type_text(field_type):
    type_id = field_type['type_id']
    group, element = divmod(type_id, _FIELD_TYPE_GROUP)
    if element == _FIELD_TYPE_NESTED:
        text = _short_name(field_type['nested_type_name'])
    elif element in _FIELD_TYPE_NAMES:
        text = _FIELD_TYPE_NAMES[element]
        if element in _FIELD_TYPE_BOUNDED_STRINGS:
            text += f'<={field_type["string_capacity"]}'
    else:
        raise InterfaceNotFoundError(f'field type id {type_id} has no .msg equivalent')
    capacity = field_type['capacity']
    return text + ('', f'[{capacity}]', f'[<={capacity}]', '[]')[group]


def _text_from_type_description(full_name):
    """Write a type that has no .msg file as .msg text from its type description."""
    lines = [f'# {full_name}, written from its rosidl type description']
    for field in _described_type(full_name)['fields']:
        lines.append(f'{_field_type_text(field["type"])} {field["name"]}')
    return '\n'.join(lines) + '\n'


@lru_cache(maxsize=None)
def _definition_text(full_name):
    """Return the own text of a type, without its dependencies."""
    package, namespace, name = full_name.split('/')
    path = _find_share_file(package, namespace, name + '.msg')
    if path is not None:
        return path.read_text(encoding='utf-8')
    return _text_from_type_description(full_name)


def _dependencies(text, package):
    """Return the non-primitive field types of .msg text as sorted ``pkg/Type`` names."""
    found = set()
    for match in _MSG_FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVE_TYPES:
            continue
        found.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return sorted(found)


def _resolve(short_or_full, namespace_hint):
    """
    Map a dependency name as written in .msg text (``pkg/Type``) to ``pkg/ns/Type``.

    In .msg files dependencies are messages; the generated text of a derived service or action
    type names its siblings (``pkg/A_Goal``) without a namespace, so those are looked up in the
    namespace of the type that refers to them when no message of that name exists.
    """
    full_name = normalize_type_name(short_or_full)
    package, namespace, name = full_name.split('/')
    if short_or_full.count('/') == 1 and namespace_hint != 'msg' \
            and _find_share_file(package, 'msg', name + '.msg') is None:
        return f'{package}/{namespace_hint}/{name}'
    return full_name


@lru_cache(maxsize=None)
def message_definition(type_name):
    """
    Return the full ``ros2msg`` message definition of an installed type, as rosbag2 writes it.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type`` or ``pkg/Type``; derived service and action types are accepted too.

    Returns
    -------
    str
        The type's own definition, then for each dependency (depth first, each once, in sorted
        order per type) a newline, a line of 80 ``=``, a line ``MSG: pkg/Type`` and its text.

    Raises
    ------
    InterfaceNotFoundError
        If the type or one of its dependencies is not installed.
    ValueError
        If `type_name` is not a valid type name.

    """
    root = normalize_type_name(type_name)
    seen = set()

    def append(full_name, depth):
        if depth > 50:
            raise InterfaceNotFoundError(f'dependencies of {root} nest deeper than 50 levels')
        package, namespace, _ = full_name.split('/')
        text = _definition_text(full_name)
        parts = [text]
        for dependency in _dependencies(text, package):
            if dependency in seen:
                continue
            seen.add(dependency)
            parts.append(f'\n{DEFINITION_SEPARATOR}\nMSG: {dependency}\n')
            parts.append(append(_resolve(dependency, namespace), depth + 1))
        return ''.join(parts)

    return append(root, 0)
