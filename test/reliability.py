# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Shared pieces of the reliability tests: requests, random requests, and what an answer must be.

:func:`request` builds a ``PlanRequest`` from plain values; :func:`requests` is a hypothesis
strategy drawing requests, valid and invalid, mostly minimum-jerk ones (closed form, a few
milliseconds), with a share of torque-change ones kept to movements the solver handles in
milliseconds; :func:`check_outcome` is the contract every answer meets: either an error status
(invalid request or unreachable) with a message naming a field of the request, or a finite
trajectory that meets the boundary conditions, or "not converged" with finite numbers.
"""

import functools
import math
import re

from geometry_msgs.msg import Point, Vector3
from hypothesis import strategies as st
from mtc_planner_msgs.msg import PlanRequest
import numpy as np

from mtc_planner.core.arm import ArmParams
from mtc_planner.ros import convert

__all__ = ['FIELD', 'REACH', 'arm_fields', 'check_outcome', 'request', 'requests']

#: Reachable hand distances from the shoulder of the Table 1 arm, m.
REACH = (0.1, 0.6)
#: A message naming one of the request's fields (as spelled in PlanRequest).
FIELD = re.compile(r'\b(request_id|model|start|goal|via_points\[\d+\]|duration|'
                   r'spring_stiffness|spring_anchor|gravity|payload_mass|sample_period|elbow|'
                   r'method|arm\.(mass|length|com|inertia|viscosity))(?!\w)')
# Boundary conditions of a successful answer: end points (m), the planner's goal_tolerance;
# rest at both ends (rad/s).
POSITION_ATOL = 1e-6
VELOCITY_ATOL = 1e-6


def arm_fields(**changes):
    """Return the Table 1 arm as PlanRequest.arm arrays, with some of them changed."""
    p = ArmParams.uno1989()
    fields = {name: [float(v) for v in getattr(p, name)]
              for name in ('mass', 'length', 'com', 'inertia', 'viscosity')}
    fields.update(changes)
    return fields


def request(request_id='r', model='min-jerk', start=(-0.175, 0.3), goal=(0.075, 0.3),
            duration=0.6, via=(), arm=None, gravity=(0.0, 0.0), anchor=(0.0, 0.0), **fields):
    """
    Return a PlanRequest (hand positions m, duration s; other fields as PlanRequest's).

    Parameters
    ----------
    request_id, model : str
        PlanRequest fields.
    start, goal : (x, y)
        Hand positions, m.
    duration : float
        Movement time, s.
    arm : dict, optional
        PlanRequest.arm arrays by name; default empty (the node's arm).
    via : sequence of (x, y)
        Via points, m.
    gravity, anchor : (x, y)
        Gravity m/s^2 and spring anchor m.
    **fields
        Other PlanRequest fields, set as given.

    """
    msg = PlanRequest(request_id=request_id, model=model, duration=float(duration), **fields)
    msg.start.x, msg.start.y = map(float, start)
    msg.goal.x, msg.goal.y = map(float, goal)
    msg.via_points = [Point(x=float(x), y=float(y)) for x, y in via]
    msg.gravity = Vector3(x=float(gravity[0]), y=float(gravity[1]))
    msg.spring_anchor.x, msg.spring_anchor.y = map(float, anchor)
    for name, value in (arm or {}).items():
        setattr(msg.arm, name, [float(v) for v in value])
    return msg


_WILD = st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, 0.0, -1.0, 1e-300])


# Strategies are built once per set of arguments: building one validates its arguments, which
# costs more than drawing from it, and the strategies below are drawn from a dozen times for
# every request.
@functools.lru_cache(maxsize=None)
def _number(low, high, wild_share):
    """Floats in [low, high], and with probability about `wild_share` a wild value."""
    normal = st.floats(low, high, allow_nan=False, allow_infinity=False)
    if not wild_share:
        return normal
    return st.one_of(*[normal] * max(1, round(1 / wild_share) - 1), _WILD)


_KIND = st.sampled_from(['in'] * 8 + ['out', 'wild'])
_UNIT = st.floats(-1.0, 1.0)
_ANGLE = st.floats(-math.pi, math.pi)
_RADIUS_OUT = st.one_of(st.floats(0.0, REACH[0] * 0.99), st.floats(REACH[1] * 1.01, 5))
_RADIUS_IN = st.floats(REACH[0] * 1.3, REACH[1] * 0.95)


@functools.lru_cache(maxsize=None)
def _hand_point(wild_share):
    """Return the strategy of :func:`_hand_points`, wild when `wild_share` is not zero."""
    return _hand_points(bool(wild_share))


@st.composite
def _hand_points(draw, wild):
    """Draw a hand position, m: mostly inside the workspace, sometimes outside or not finite."""
    kind = draw(_KIND) if wild else 'in'
    if kind == 'wild':
        return (draw(_WILD), draw(_UNIT))
    angle = draw(_ANGLE)
    radius = draw(_RADIUS_OUT if kind == 'out' else _RADIUS_IN)
    return (radius * math.cos(angle), radius * math.sin(angle))


_SHARE = st.floats(0.0, 1.0)
_TORQUE_CHANGE_MODELS = st.sampled_from(['min-torque-change', ''])
_BAD_MODELS = st.sampled_from(['min-snap', 'MIN-JERK', ' min-jerk'])
_ID = st.integers(0, 2**62)
_GRAVITY = st.sampled_from([(0.0, 0.0), (0.0, 9.81)])
_ELBOW = st.sampled_from(['', 'positive', 'negative'])
_TORQUE_CHANGE_PERIOD = st.sampled_from([0.0, 2e-3, 5e-3])
_ARM_FIELD = st.sampled_from(['mass', 'length', 'com', 'inertia', 'viscosity'])
_ARM_VALUE = st.one_of(st.lists(_WILD, min_size=2, max_size=2),
                       st.lists(st.floats(0.01, 1.0), min_size=1, max_size=3))


@functools.lru_cache(maxsize=None)
def _or_zero(low, high, wild_share):
    """Zero (the field's default), or a float as drawn by :func:`_number`."""
    return st.one_of(st.just(0.0), _number(low, high, wild_share))


@functools.lru_cache(maxsize=None)
def _via_points(wild_share, max_via):
    """Return the strategy of up to `max_via` via points (:func:`_hand_point`)."""
    return st.lists(_hand_point(wild_share), max_size=max_via)


@st.composite
def requests(draw, torque_change_share=0.1, wild_share=0.15, max_via=2):
    """
    Draw a PlanRequest, valid or not.

    Parameters
    ----------
    draw : callable
        Hypothesis's draw (given by ``st.composite``).
    torque_change_share : float
        Share of min-torque-change requests (the rest are min-jerk, or an unknown model now
        and then). Their movements are kept short and simple (no via point, no spring, no
        gravity) so that the solver answers in milliseconds.
    wild_share : float
        Share of each field drawn from wild values (NaN, infinities, huge, zero, negative).
    max_via : int
        Most via points of a minimum-jerk request.

    """
    roll = draw(_SHARE)
    if roll < torque_change_share:
        # Empty: the planner's default model, min-torque-change.
        model = draw(_TORQUE_CHANGE_MODELS)
    elif wild_share and roll > 0.98:
        model = draw(_BAD_MODELS)
    else:
        model = 'min-jerk'
    torque_change = model in ('min-torque-change', '')
    start = draw(_hand_point(wild_share))
    goal = draw(_hand_point(wild_share))
    duration = draw(_number(0.3, 1.5, wild_share))
    fields = {'request_id': f'h-{draw(_ID)}'}
    via = []
    if not torque_change:
        via = draw(_via_points(wild_share, max_via))
        fields['sample_period'] = draw(_or_zero(1e-3, 2e-2, wild_share))
        fields['spring_stiffness'] = draw(_or_zero(0.0, 100.0, wild_share))
        anchor = draw(_hand_point(wild_share))
        gravity = draw(_GRAVITY)
        fields['payload_mass'] = draw(_or_zero(0.0, 1.0, wild_share))
        fields['elbow'] = draw(_ELBOW)
    else:
        anchor, gravity = (0.0, 0.0), (0.0, 0.0)
        fields['sample_period'] = draw(_TORQUE_CHANGE_PERIOD)
    arm = None
    if wild_share and draw(_SHARE) < wild_share:
        name = draw(_ARM_FIELD)
        value = draw(_ARM_VALUE)
        arm = arm_fields(**{name: value})
    return request(model=model, start=start, goal=goal, duration=duration, via=via, arm=arm,
                   gravity=gravity, anchor=anchor, **fields)


def _message_points(msg):
    return {name: np.array([getattr(msg, name).x, getattr(msg, name).y])
            for name in ('start', 'goal')}


def check_outcome(msg, outcome):
    """
    Assert that `outcome` (a PlanOutcome) is an acceptable answer to the PlanRequest `msg`.

    An error status comes with no trajectory and a message naming a field; a success is finite,
    starts at ``start`` and ends at ``goal`` at rest, lasts ``duration`` (when given) and
    passes every via point; "not converged" is finite.
    """
    where = f'request {msg.request_id}: {outcome.message}'
    assert outcome.request_id == msg.request_id, where
    assert outcome.non_finite_field() is None, where
    if outcome.status in (convert.STATUS_INVALID_REQUEST, convert.STATUS_UNREACHABLE):
        assert outcome.t.size == 0, where
        assert FIELD.search(outcome.message), f'no field named: {where}'
        return
    assert outcome.status in (convert.STATUS_SUCCESS, convert.STATUS_NOT_CONVERGED), where
    assert outcome.t.size >= 2 and outcome.q.shape == (outcome.t.size, 2), where
    if outcome.status != convert.STATUS_SUCCESS:
        return
    ends = _message_points(msg)
    assert outcome.t[0] == 0.0, where
    if msg.duration > 0:
        # Published times are (sec, nanosec) stamps: exact to the nanosecond.
        assert abs(outcome.t[-1] - msg.duration) <= 0.6e-9, where
    np.testing.assert_allclose(outcome.hand[0], ends['start'], rtol=0, atol=POSITION_ATOL,
                               err_msg=where)
    np.testing.assert_allclose(outcome.hand[-1], ends['goal'], rtol=0, atol=POSITION_ATOL,
                               err_msg=where)
    np.testing.assert_allclose(outcome.qd[[0, -1]], 0.0, rtol=0, atol=VELOCITY_ATOL,
                               err_msg=where)
    assert np.all(np.diff(outcome.t) > 0), where
    assert outcome.via_times.shape == (len(msg.via_points),), where
    for k, point in enumerate(msg.via_points):
        # The via point is passed at via_times[k], between two samples: within the distance
        # the hand covers in one sample period.
        step = np.max(np.linalg.norm(np.diff(outcome.hand, axis=0), axis=1))
        distance = np.min(np.linalg.norm(outcome.hand - [point.x, point.y], axis=1))
        assert distance <= step + POSITION_ATOL, f'via_points[{k}] missed: {where}'
        assert 0.0 < outcome.via_times[k] < outcome.t[-1], where
