# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""The arm's URDF, read back by an independent parser (yourdfpy) and checked against Arm."""

import io
import math

import numpy as np
import pytest
import yourdfpy

from mtc_planner.core.arm import Arm, ArmParams
from mtc_planner.core.urdf import (
    arm_urdf,
    central_inertia,
    END_LINK,
    joint_names,
    link_names,
    ROOT_LINK,
)

TWO = ArmParams.uno1989()
# Table 1 plus a hand link (0.12 m), as the three-link arm of bench/ and the solver tests.
THREE = ArmParams(mass=(0.9, 1.1, 0.4), length=(0.25, 0.35, 0.12), com=(0.11, 0.15, 0.05),
                  inertia=(0.065, 0.100, 0.0015), viscosity=(0.08, 0.08, 0.05))
LIMITS = dict(position_lower=-2.5, position_upper=2.9, velocity=50.0, effort=100.0)


def _load(text):
    return yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False,
                              build_collision_scene_graph=False, load_collision_meshes=False)


@pytest.mark.parametrize('params', [TWO, THREE], ids=['two_links', 'three_links'])
def test_forward_kinematics_through_the_joint_chain_equals_the_arm(params):
    robot = _load(arm_urdf(params, **LIMITS))
    arm = Arm(params)
    assert robot.actuated_joint_names == joint_names(params.n)
    rng = np.random.default_rng(18)
    for q in rng.uniform(-2.5, 2.9, size=(25, params.n)):
        robot.update_cfg(q)
        hand = robot.get_transform(END_LINK, ROOT_LINK)
        np.testing.assert_allclose(hand[:2, 3], arm.forward_kinematics(q), rtol=0, atol=1e-12)
        assert abs(hand[2, 3]) <= 1e-15
        # The hand's x axis points along the last link: absolute angle = sum of the joints.
        assert math.isclose(math.atan2(hand[1, 0], hand[0, 0]),
                            math.remainder(float(np.sum(q)), 2 * math.pi), abs_tol=1e-12)
        points = arm.joint_positions(q)
        for k, link in enumerate(link_names(params.n)):
            origin = robot.get_transform(link, ROOT_LINK)[:2, 3]
            np.testing.assert_allclose(origin, points[k], rtol=0, atol=1e-12)


@pytest.mark.parametrize('params', [TWO, THREE], ids=['two_links', 'three_links'])
def test_masses_centres_of_mass_and_inertias_equal_the_parameters(params):
    robot = _load(arm_urdf(params, **LIMITS))
    for i, link in enumerate(link_names(params.n)):
        inertial = robot.link_map[link].inertial
        assert inertial.mass == params.mass[i]
        np.testing.assert_array_equal(inertial.origin[:3, 3], [params.com[i], 0.0, 0.0])
        np.testing.assert_array_equal(inertial.origin[:3, :3], np.eye(3))
        tensor = inertial.inertia
        # Parallel-axis theorem back to the proximal joint: Table 1's I_i.
        assert math.isclose(tensor[2, 2] + params.mass[i] * params.com[i] ** 2,
                            params.inertia[i], rel_tol=1e-14)
        # A physical inertia: non-negative eigenvalues and the triangle inequality.
        diag = np.diag(tensor)
        assert np.all(np.linalg.eigvalsh(tensor) >= 0)
        assert np.all(diag <= diag.sum() - diag + 1e-15)
    # Table 1, worked by hand: I_1 - M_1 S_1^2 = 0.065 - 0.9 * 0.11^2 = 0.05411 kg m^2.
    assert math.isclose(robot.link_map['upper_arm'].inertial.inertia[2, 2], 0.05411,
                        rel_tol=1e-12)
    assert robot.link_map[ROOT_LINK].inertial is None
    assert robot.link_map[END_LINK].inertial is None


def test_joint_limits_and_axes_are_the_simulators():
    text = arm_urdf(TWO, position_lower=[-6.0, -3.0], position_upper=[6.0, 3.0],
                    velocity=[50.0, 40.0], effort=100.0)
    robot = _load(text)
    for i, name in enumerate(joint_names(2)):
        joint = robot.joint_map[name]
        assert joint.type == 'revolute'
        np.testing.assert_array_equal(joint.axis, [0.0, 0.0, 1.0])
        assert (joint.limit.lower, joint.limit.upper) == ([-6.0, -3.0][i], [6.0, 3.0][i])
        assert joint.limit.velocity == [50.0, 40.0][i]
        assert joint.limit.effort == 100.0
    assert robot.joint_map['end_effector_joint'].type == 'fixed'
    assert robot.base_link == ROOT_LINK


def test_unbounded_positions_make_continuous_joints_and_a_payload_sits_in_the_hand():
    robot = _load(arm_urdf(TWO, velocity=50.0, effort=100.0, payload_mass=0.5))
    assert {robot.joint_map[n].type for n in joint_names(2)} == {'continuous'}
    payload = robot.link_map[END_LINK].inertial
    assert payload.mass == 0.5
    np.testing.assert_array_equal(payload.inertia, np.zeros((3, 3)))


def test_visuals_are_cylinders_as_long_as_the_links():
    robot = _load(arm_urdf(THREE, **LIMITS))
    for i, link in enumerate(link_names(3)):
        body = robot.link_map[link].visuals[0]
        assert body.geometry.cylinder.length == THREE.length[i]
        # Pitched onto the link's x axis and centred on it.
        np.testing.assert_allclose(body.origin[:3, 2], [1.0, 0.0, 0.0], atol=1e-15)
        np.testing.assert_allclose(body.origin[:3, 3], [THREE.length[i] / 2, 0, 0])


def test_central_inertia_clips_round_off_only():
    params = ArmParams(mass=(1.0, 2.0), length=(0.3, 0.3), com=(0.1, 0.2),
                       inertia=(0.01 * (1 - 1e-12), 0.1), viscosity=(0.0, 0.0))
    np.testing.assert_allclose(central_inertia(params), [0.0, 0.1 - 2.0 * 0.04], atol=1e-17)


@pytest.mark.parametrize('kwargs, field', [
    (dict(velocity=math.inf, effort=1.0), 'velocity'),
    (dict(velocity=1.0, effort=0.0), 'effort'),
    (dict(velocity=1.0, effort=1.0, position_lower=1.0, position_upper=0.0), 'position_lower'),
    (dict(velocity=1.0, effort=1.0, position_lower=-1.0), 'position limits'),
    (dict(velocity=1.0, effort=1.0, payload_mass=-1.0), 'payload_mass'),
    (dict(velocity=1.0, effort=1.0, names=['a']), 'names'),
])
def test_bad_arguments_are_named(kwargs, field):
    with pytest.raises(ValueError, match=field):
        arm_urdf(TWO, **kwargs)
