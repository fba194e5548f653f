# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The learning controller's plant over ROS (``SimulatorPlant``) against a simulator process.

Rollouts measured from the streamed joint_states and from the executed_trajectory record are
compared with each other and with the core's in-process plant on the same arm (an independent
process integrating the same RK4 scheme); refusals, aborts, samples off the simulator's grid,
a missing simulator and cancellation raise typed errors within their timeouts.
"""

import threading

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from mtc_planner.core.arm import Arm
from mtc_planner.core.minjerk import joint_trajectory, minimum_jerk
from mtc_planner.core.plant import ModelPlant
from mtc_planner.core.targets import MOVEMENTS
from mtc_planner.ros.dds_env import local_ros_env
from mtc_planner.ros.ilc import (
    MEASUREMENTS,
    RolloutTimeout,
    SimulatorError,
    SimulatorPlant,
    SimulatorUnavailable,
)
from rosutil import ProcessGroup

pytestmark = pytest.mark.ros

TIMEOUT = 60.0
MOVEMENT = MOVEMENTS['fig3b']
# The arm at rest in the horizontal plane (theta rad, theta_dot rad/s, z N m).
REST = np.array([0.5, 1.7, 0.0, 0.0, 0.0, 0.0])


class Plants:
    """A simulator process and, in this process, a lifecycle node with one plant per mode."""

    def __init__(self, root, namespace='/plant', sim_params=()):
        self.group = ProcessGroup(root, local_ros_env())
        self.sim = self.group.start(self.group.module(
            'mtc_planner.ros.arm_sim', '--ros-args', '-r', f'__ns:={namespace}',
            *(arg for p in sim_params for arg in ('-p', p)), real_time=False),
            name='arm_sim')
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = LifecycleNode('plant_test', namespace=namespace, context=self.context)
        self.plants = {m: SimulatorPlant(self.node, TIMEOUT, 20_000, m) for m in MEASUREMENTS}
        for measurement, plant in self.plants.items():
            # Rollout ids must differ between the plants that share the simulator.
            plant.prefix = measurement
        # Nothing serves this namespace.
        self.nowhere_node = LifecycleNode('nowhere_test', namespace='/nowhere',
                                          context=self.context)
        self.nowhere = SimulatorPlant(self.nowhere_node, 0.3, 100)
        self.executor = SingleThreadedExecutor(context=self.context)
        for node in (self.node, self.nowhere_node):
            assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
            assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
            self.executor.add_node(node)
        self.spinner = threading.Thread(target=self.executor.spin, daemon=True)
        self.spinner.start()

    def close(self):
        self.group.stop_all()
        self.executor.shutdown()
        self.spinner.join(timeout=5.0)
        for node in (self.node, self.nowhere_node):
            node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture(scope='module')
def plants(tmp_path_factory):
    plants = Plants(tmp_path_factory.mktemp('plant'))
    try:
        for plant in plants.plants.values():
            plant.wait_ready(TIMEOUT, REST)
        yield plants
    finally:
        plants.close()


def _min_jerk():
    """Return the minimum-jerk movement's initial state, times and torques on Table 1's arm."""
    arm = Arm()
    joints = joint_trajectory(minimum_jerk(MOVEMENT.start, MOVEMENT.goal, MOVEMENT.duration,
                                           dt=1e-3), arm)
    x0 = np.concatenate([joints.q[0], joints.qd[0], joints.torque[0]])
    return x0, joints.t, joints.torque


def test_both_measurements_give_the_states_of_the_in_process_plant(plants):
    x0, t, z = _min_jerk()
    # A perturbed initial state as the learner sends them (eq. A.7), torque shifted too.
    x0 = x0 + np.r_[0.0, 0.0, 1e-6, 0.0, 0.0, 1e-6]
    z = z + np.r_[0.0, 1e-6]
    measured = {m: plant.rollout(x0, t, z) for m, plant in plants.plants.items()}
    assert measured['joint_states'].shape == (t.size, 6)
    assert np.array_equal(measured['joint_states'], measured['executed_trajectory'])
    reference = ModelPlant(Arm()).rollout(x0, t, z)
    np.testing.assert_allclose(measured['joint_states'], reference, rtol=0.0, atol=1e-12)
    # The simulator interpolates the profile onto its step grid: equal to round-off.
    np.testing.assert_allclose(measured['joint_states'][:, 4:], z, rtol=0.0, atol=1e-12)


def test_lost_joint_states_are_taken_from_the_rollout_record(plants, monkeypatch):
    plant = plants.plants['joint_states']
    x0, t, z = _min_jerk()
    complete = plants.plants['executed_trajectory'].rollout(x0, t, z)
    # Lose every tenth sample on the way to the plant.
    seen = []
    keep = plant._on_joint_state

    def lossy(data):
        seen.append(data)
        if len(seen) % 10:
            keep(data)

    monkeypatch.setattr(plant, '_on_joint_state', lossy)
    subscription = plant._subs[1]
    monkeypatch.setattr(subscription, 'callback', lossy)
    measured = plant.rollout(x0, t, z)
    np.testing.assert_array_equal(measured, complete)
    assert plant.filled >= t.size // 10
    assert plant.lost == plant.filled


def test_a_simulator_streaming_every_kth_sample_is_completed_from_its_record(tmp_path):
    # fast.joint_states_every = 7: the samples not streamed come from the record, and none
    # of them counts as lost.
    plants = Plants(tmp_path, namespace='/plant_every_7',
                    sim_params=['fast.joint_states_every:=7'])
    try:
        for plant in plants.plants.values():
            plant.wait_ready(TIMEOUT, REST)
        x0, t, z = _min_jerk()
        streamed = plants.plants['joint_states']
        measured = streamed.rollout(x0, t, z)
        np.testing.assert_array_equal(measured, plants.plants['executed_trajectory'].rollout(
            x0, t, z))
        np.testing.assert_allclose(measured, ModelPlant(Arm()).rollout(x0, t, z), rtol=0.0,
                                   atol=1e-12)
        published = len(range(0, t.size, 7)) + ((t.size - 1) % 7 != 0)
        assert streamed.filled == t.size - published
        assert streamed.lost == 0
    finally:
        plants.close()


@pytest.mark.parametrize('measurement', MEASUREMENTS)
def test_an_aborted_rollout_raises_with_the_simulator_reason(plants, measurement):
    x0 = REST
    t = np.arange(301) * 1e-3
    # A ramp to 1000 N m crosses the simulator's limits.torque (100 N m).
    z = np.outer(t / t[-1], [1000.0, 0.0])
    with pytest.raises(SimulatorError, match='aborted by the simulator.*torque'):
        plants.plants[measurement].rollout(x0, t, z)
    # The arm is halted until a reset: the next rollout resets it and runs.
    still = plants.plants[measurement].rollout(x0, t, np.zeros_like(z))
    np.testing.assert_array_equal(still[:, :2], np.tile(x0[:2], (t.size, 1)))


def test_refusals_and_samples_off_the_grid_raise(plants):
    plant = plants.plants['joint_states']
    t = np.arange(101) * 1e-3
    with pytest.raises(SimulatorError, match='refused the reset.*outside the position'):
        plant.rollout(np.r_[0.5, 4.0, 0.0, 0.0, 0.0, 0.0], t, np.zeros((t.size, 2)))
    with pytest.raises(SimulatorError, match='rejected.*differs from'):
        plant.rollout(REST, t, np.ones((t.size, 2)))
    # 1.5 ms samples: the simulator steps at 1 ms, so every other sample time has no sample.
    off = np.arange(11) * 1.5e-3
    with pytest.raises(SimulatorError,
                       match='no sample at t = 0.0015 s .5 of 11 sample times missing'):
        plant.rollout(REST, off, np.zeros((off.size, 2)))


def test_no_simulator_raises_within_the_timeout(plants):
    with pytest.raises(SimulatorUnavailable, match='service /nowhere/reset'):
        plants.nowhere.wait_ready(0.3, REST)
    t = np.arange(11) * 1e-3
    with pytest.raises(RolloutTimeout, match='did not answer the reset'):
        plants.nowhere.rollout(np.zeros(6), t, np.zeros((t.size, 2)))


def test_cancel_fails_rollouts_until_resumed(plants):
    plant = plants.plants['executed_trajectory']
    x0, t, z = _min_jerk()
    plant.cancel('stopped by the test')
    try:
        with pytest.raises(SimulatorError, match='stopped by the test'):
            plant.rollout(x0, t, z)
    finally:
        plant.resume()
    assert plant.rollout(x0, t, z).shape == (t.size, 6)
