# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""The interface package: every type imports, round-trips through CDR, and documents its units."""

import importlib
from pathlib import Path
import re

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

MSG_DEFS = Path(__file__).resolve().parents[1] / 'msg_defs'
INTERFACES = sorted(p for kind in ('msg', 'srv', 'action')
                    for p in (MSG_DEFS / kind).glob(f'*.{kind}'))

# Field names that carry no physical quantity and need no unit in their comment.
UNITLESS = re.compile(r'(id|status|state|message|model|method|elbow|path|topics|'
                      r'iteration|iterations|rollouts|samples|message_counts|stamp|'
                      r'bytes_written|success|request|result|trajectory|arm)$')
UNIT = re.compile(r'\b(m|s|rad|kg|N|m/s\^2|rad/s|rad/s\^2|N\*m|N/m|kg\*m\^2|N\*m\*s/rad|'
                  r'N\^2\*m\^2/s|m\^2/s\^5)\b|STATUS_|STATE_')


def _types(path):
    """Return the Python classes a .msg/.srv/.action file generates, as (name, class)."""
    kind = path.suffix[1:]
    module = importlib.import_module(f'mtc_planner_msgs.{kind}')
    cls = getattr(module, path.stem)
    if kind == 'msg':
        return [(path.stem, cls)]
    if kind == 'srv':
        return [(f'{path.stem}.Request', cls.Request), (f'{path.stem}.Response', cls.Response)]
    return [(f'{path.stem}.{part}', getattr(cls, part)) for part in ('Goal', 'Result', 'Feedback')]


def _fill(msg, rng):
    """Set every field of `msg` to a non-default value, recursing into nested messages."""
    for name, type_name in msg.get_fields_and_field_types().items():
        value = getattr(msg, name)
        if type_name in ('double', 'float'):
            setattr(msg, name, float(rng.normal()))
        elif type_name.startswith(('uint', 'int', 'octet', 'byte')):
            setattr(msg, name, int(rng.integers(1, 100)))
        elif type_name == 'boolean':
            setattr(msg, name, True)
        elif type_name == 'string':
            setattr(msg, name, f'{name}-{rng.integers(1000)}')
        elif type_name.startswith('sequence<double'):
            setattr(msg, name, rng.normal(size=3).tolist())
        elif type_name.startswith('sequence<uint64'):
            setattr(msg, name, [1, 2, 3])
        elif type_name.startswith('sequence<string'):
            setattr(msg, name, ['a', 'b'])
        elif type_name.startswith('sequence<'):
            element_type = type(msg).SLOT_TYPES[list(msg.get_fields_and_field_types()).index(
                name)].value_type
            pkg, _, cls_name = (element_type.namespaces[0], None, element_type.name)
            cls = getattr(importlib.import_module(f'{pkg}.msg'), cls_name)
            setattr(msg, name, [_fill(cls(), rng) for _ in range(2)])
        elif hasattr(value, 'get_fields_and_field_types'):
            _fill(value, rng)
    return msg


def _as_dict(msg):
    """Return the message as nested plain Python values, for comparison."""
    if hasattr(msg, 'get_fields_and_field_types'):
        return {name: _as_dict(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)) or type(msg).__name__ == 'array':
        return [_as_dict(v) for v in msg]
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    return msg


def test_the_interface_files_are_found():
    names = {p.name for p in INTERFACES}
    assert {'PlanRequest.msg', 'PlanResult.msg', 'ComputePlan.srv', 'ResetArm.srv'} <= names


@pytest.mark.parametrize('path', INTERFACES, ids=lambda p: p.name)
def test_round_trip_through_cdr(path):
    rng = np.random.default_rng(20260101)
    for name, cls in _types(path):
        original = _fill(cls(), rng)
        decoded = deserialize_message(serialize_message(original), cls)
        assert _as_dict(decoded) == _as_dict(original), name


@pytest.mark.parametrize('path', sorted((MSG_DEFS / 'msg').glob('*.msg')) +
                         sorted((MSG_DEFS / 'srv').glob('*.srv')) +
                         sorted((MSG_DEFS / 'action').glob('*.action')), ids=lambda p: p.name)
def test_every_field_is_commented_with_its_unit(path):
    for number, line in enumerate(path.read_text().splitlines(), 1):
        code, _, comment = line.partition('#')
        words = code.split()
        if len(words) < 2 or '=' in code:
            continue  # blank, comment-only, separator, or a constant
        field = words[1]
        assert comment.strip(), f'{path.name}:{number}: field {field} has no comment'
        if not UNITLESS.search(field) and not words[0].startswith(('string', 'bool')):
            assert UNIT.search(comment) or 'empty' in comment, (
                f'{path.name}:{number}: comment of {field} states no unit')


def test_plan_result_status_constants():
    from mtc_planner_msgs.msg import PlanResult
    codes = [PlanResult.STATUS_SUCCESS, PlanResult.STATUS_INVALID_REQUEST,
             PlanResult.STATUS_UNREACHABLE, PlanResult.STATUS_NOT_CONVERGED,
             PlanResult.STATUS_INTERNAL_ERROR]
    assert len(set(codes)) == 5 and PlanResult.STATUS_SUCCESS == 0
