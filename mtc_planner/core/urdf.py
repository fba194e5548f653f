# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The planar n-link arm as a URDF robot description (for robot_state_publisher and viewers).

The tree, for n links (names for n = 2 in brackets)::

    shoulder (root link: the fixed frame of every marker, X right, Y forward, Z up)
      └─ joint ``shoulder`` (revolute about z, at the origin)
           └─ link ``upper_arm``
                └─ joint ``elbow`` (revolute about z, at x = L_1)
                     └─ link ``forearm``
                          └─ joint ``end_effector_joint`` (fixed, at x = L_n)
                               └─ link ``end_effector`` (the hand point)

Links 3, 4, ... are ``hand``, ``link_4``, ...; joints 3, 4, ... ``wrist``, ``joint4``, ...
(:func:`link_names`, :func:`joint_names`, the names of
:func:`mtc_planner.core.arm.joint_names`). Every link frame sits at its proximal joint with
x along the link, so joint i's origin is ``(L_{i-1}, 0, 0)`` in link i-1 and the joint angle
is the relative angle theta_i of :mod:`mtc_planner.core.arm`; the chain's forward kinematics
is that of :meth:`~mtc_planner.core.arm.Arm.forward_kinematics`.

Inertia: :class:`~mtc_planner.core.arm.ArmParams` gives I_i about the PROXIMAL joint (Table 1
of Uno et al. 1989); URDF's ``<inertia>`` is about the centre of mass, at ``(S_i, 0, 0)``, so
``izz = I_i - M_i S_i^2`` (parallel-axis theorem). The planar model says nothing about the
other axes: the link is taken as slender along x (``ixx`` = 0, ``iyy`` = ``izz``, products
0), which meets the triangle inequality of a physical inertia. A payload held in the hand is
a point mass on ``end_effector``. Visuals are cylinders along each link (radius
:data:`LINK_RADIUS`) and a sphere at each joint.

Joint limits are the simulator's guards: position (revolute; ``continuous`` when both bounds
are infinite), velocity (rad/s) and effort (torque, N m), which must be finite.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence
from xml.etree import ElementTree

import numpy as np

from mtc_planner.core.arm import ArmParams, joint_names as _joint_names

__all__ = ['ROOT_LINK', 'END_LINK', 'LINK_RADIUS', 'link_names', 'joint_names', 'arm_urdf',
           'central_inertia']

#: The root frame: the shoulder, fixed in the world.
ROOT_LINK = 'shoulder'
#: The hand point at the distal end of the last link.
END_LINK = 'end_effector'
#: Radius of the links' cylinder visuals, m.
LINK_RADIUS = 0.02
_NAMED_LINKS = ('upper_arm', 'forearm', 'hand')
_COLOURS = ((0.80, 0.45, 0.20, 1.0), (0.25, 0.50, 0.80, 1.0))


def link_names(n: int) -> list[str]:
    """Return the names of the n moving links, shoulder first."""
    return [_NAMED_LINKS[i] if i < len(_NAMED_LINKS) else f'link_{i + 1}' for i in range(n)]


def joint_names(n: int) -> list[str]:
    """Return the names of the n revolute joints, shoulder first (``joint_states`` names)."""
    return list(_joint_names(n))


def central_inertia(params: ArmParams) -> np.ndarray:
    """
    Return each link's inertia about its centre of mass, kg m^2, shape (n,).

    ``I_i - M_i S_i^2`` (ArmParams' I_i is about the proximal joint); round-off below zero
    (allowed by ArmParams' parallel-axis slack) is clipped to 0.
    """
    return np.maximum(params.inertia - params.mass * params.com ** 2, 0.0)


def _num(value: float) -> str:
    """Return a float as the shortest text that reads back to the same double."""
    return repr(float(value))


def _vec(*values) -> str:
    return ' '.join(_num(v) for v in values)


def _per_joint(name: str, value, n: int) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    if np.any(np.isnan(arr)):
        raise ValueError(f'{name} must not be NaN, got {arr.tolist()}')
    return arr


def arm_urdf(params: ArmParams, *, position_lower=-math.inf, position_upper=math.inf,
             velocity=math.inf, effort=math.inf, payload_mass: float = 0.0,
             name: str = 'mtc_arm', names: Optional[Sequence[str]] = None) -> str:
    """
    Return the URDF (XML text) of a planar arm.

    Parameters
    ----------
    params : ArmParams
        Link lengths L_i, m, masses M_i, kg, centres of mass S_i, m, and inertias I_i about
        the proximal joint, kg m^2, each shape (n,).
    position_lower, position_upper : float or array_like, shape (n,)
        Joint angle range, rad (both infinite: a ``continuous`` joint).
    velocity : float or array_like, shape (n,)
        Largest |theta_dot_i|, rad/s; must be finite.
    effort : float or array_like, shape (n,)
        Largest |z_i|, N m; must be finite.
    payload_mass : float
        Point mass held in the hand, kg (an inertial on ``end_effector`` when > 0).
    name : str
        The robot's name.
    names : sequence of str, optional
        Joint names, default :func:`joint_names`.

    Returns
    -------
    str
        The URDF document, with an XML declaration.

    Raises
    ------
    ValueError
        Naming the argument: a non-positive link length, infinite velocity or effort, a
        lower bound not below the upper one, a negative payload, wrong name count.

    """
    if not isinstance(params, ArmParams):
        raise ValueError(f'params must be an ArmParams, got {type(params).__name__}')
    n = params.n
    if np.any(params.length <= 0):
        raise ValueError(f'params.length must be positive, got {params.length.tolist()}')
    lower = _per_joint('position_lower', position_lower, n)
    upper = _per_joint('position_upper', position_upper, n)
    vel = _per_joint('velocity', velocity, n)
    eff = _per_joint('effort', effort, n)
    for label, arr in (('velocity', vel), ('effort', eff)):
        if not np.all(np.isfinite(arr) & (arr > 0)):
            raise ValueError(f'{label} limits must be finite and positive, got {arr.tolist()}')
    if np.any(lower >= upper):
        raise ValueError(f'position_lower {lower.tolist()} must be below position_upper '
                         f'{upper.tolist()}')
    payload = float(payload_mass)
    if not (math.isfinite(payload) and payload >= 0):
        raise ValueError(f'payload_mass must be finite and >= 0 kg, got {payload_mass!r}')
    joints = list(joint_names(n) if names is None else names)
    if len(joints) != n:
        raise ValueError(f'names must have {n} entries, got {len(joints)}')
    links = link_names(n)
    izz = central_inertia(params)

    robot = ElementTree.Element('robot', name=name)
    for k, rgba in enumerate(_COLOURS):
        material = ElementTree.SubElement(robot, 'material', name=f'link_colour_{k}')
        ElementTree.SubElement(material, 'color', rgba=_vec(*rgba))
    ElementTree.SubElement(robot, 'link', name=ROOT_LINK)
    parent, offset = ROOT_LINK, 0.0
    for i in range(n):
        length = float(params.length[i])
        link = ElementTree.SubElement(robot, 'link', name=links[i])
        inertial = ElementTree.SubElement(link, 'inertial')
        ElementTree.SubElement(inertial, 'origin', xyz=_vec(params.com[i], 0, 0), rpy='0 0 0')
        ElementTree.SubElement(inertial, 'mass', value=_num(params.mass[i]))
        ElementTree.SubElement(inertial, 'inertia', ixx='0.0', ixy='0.0', ixz='0.0',
                               iyy=_num(izz[i]), iyz='0.0', izz=_num(izz[i]))
        # A cylinder's axis is its z: pitch it by pi/2 onto the link's x.
        visual = ElementTree.SubElement(link, 'visual', name=f'{links[i]}_body')
        ElementTree.SubElement(visual, 'origin', xyz=_vec(length / 2, 0, 0),
                               rpy=_vec(0, math.pi / 2, 0))
        geometry = ElementTree.SubElement(visual, 'geometry')
        ElementTree.SubElement(geometry, 'cylinder', radius=_num(LINK_RADIUS),
                               length=_num(length))
        ElementTree.SubElement(visual, 'material', name=f'link_colour_{i % len(_COLOURS)}')
        joint_visual = ElementTree.SubElement(link, 'visual', name=f'{joints[i]}_sphere')
        ElementTree.SubElement(joint_visual, 'origin', xyz='0 0 0', rpy='0 0 0')
        ElementTree.SubElement(ElementTree.SubElement(joint_visual, 'geometry'), 'sphere',
                               radius=_num(1.5 * LINK_RADIUS))

        continuous = math.isinf(lower[i]) and math.isinf(upper[i])
        joint = ElementTree.SubElement(robot, 'joint', name=joints[i],
                                       type='continuous' if continuous else 'revolute')
        ElementTree.SubElement(joint, 'parent', link=parent)
        ElementTree.SubElement(joint, 'child', link=links[i])
        ElementTree.SubElement(joint, 'origin', xyz=_vec(offset, 0, 0), rpy='0 0 0')
        ElementTree.SubElement(joint, 'axis', xyz='0 0 1')
        limit = {'effort': _num(eff[i]), 'velocity': _num(vel[i])}
        if not continuous:
            if not (math.isfinite(lower[i]) and math.isfinite(upper[i])):
                raise ValueError(f'joint {joints[i]}: position limits must be both finite or '
                                 f'both infinite, got [{lower[i]}, {upper[i]}]')
            limit.update(lower=_num(lower[i]), upper=_num(upper[i]))
        ElementTree.SubElement(joint, 'limit', **limit)
        parent, offset = links[i], length

    end = ElementTree.SubElement(robot, 'link', name=END_LINK)
    if payload > 0:
        inertial = ElementTree.SubElement(end, 'inertial')
        ElementTree.SubElement(inertial, 'origin', xyz='0 0 0', rpy='0 0 0')
        ElementTree.SubElement(inertial, 'mass', value=_num(payload))
        ElementTree.SubElement(inertial, 'inertia', ixx='0.0', ixy='0.0', ixz='0.0',
                               iyy='0.0', iyz='0.0', izz='0.0')
    joint = ElementTree.SubElement(robot, 'joint', name=f'{END_LINK}_joint', type='fixed')
    ElementTree.SubElement(joint, 'parent', link=parent)
    ElementTree.SubElement(joint, 'child', link=END_LINK)
    ElementTree.SubElement(joint, 'origin', xyz=_vec(offset, 0, 0), rpy='0 0 0')
    ElementTree.indent(robot)
    return '<?xml version="1.0"?>\n' + ElementTree.tostring(robot, encoding='unicode') + '\n'
