# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
``mtc-demo``: the whole system on the simulated arm, in one command (``make demo``).

It starts the nodes as separate processes (planner, arm simulator and, where its module is
installed, the MCAP recorder) with local-only DDS discovery on a domain of their own, waits
until they are on the ROS graph (node names, services, the recorder's subscriptions: no
sleeps), runs the scenarios, prints a short summary and stops the processes: SIGINT, then
SIGTERM, then SIGKILL and a clean-up of the shared memory a killed process leaves, whatever
happens, Ctrl-C and SIGTERM included.

Scenarios are run in order from :data:`SCENARIOS`; each is a function of a :class:`Demo`
(the running system) returning its figures and summary lines, and names the nodes it needs
(a scenario whose node is not installed is skipped, and the summary says so):

1. ``plan_and_play``: plan a minimum torque-change movement (``plan_movement`` action), play
   the planned torques on the simulator from the planned initial state, compare the planned
   and executed hand paths;
2. ``learn`` (learning controller): learn the movement on the simulated arm, compare with
   the plan;
3. ``learn_unknown_payload`` (learning controller): give the simulated arm 0.5 kg more than
   the models know (lifecycle reconfiguration), show the plan missing the goal open loop, and
   learn the movement on the heavier arm;
4. ``learn_noisy`` (learning controller): give the simulated arm sensor noise (1e-4 rad and
   rad/s) and motor noise (``noise.*``), learn with the goal's ``measurement_noise``, and
   print the terminal error, measured under noise and of the learned command played on the
   noise-free model, against the noise level;
5. ``double_step``: the target jumps mid-movement (Flash & Henis 1991): the simulator is
   reconfigured to run in real time in the free plane, a goal is published on ``goal`` and,
   100 ms into its movement, a second one; the planner takes the moving arm over (no reset),
   with each model; the executed hand paths and speeds go to ``double_step.png``.

With ``--arm FILE`` (the file of ``mtc-plan --arm``, any number of links) every node gets that
arm as its parameters and the scenarios of :mod:`mtc_planner.cli.demo_arm` run instead
(``arm_plan_and_play``, ``arm_learn``): a hand goal whose final posture, on a redundant arm,
the criterion chooses, played on the simulator and learned by the learning controller; the
plant is in the free plane and ``--movement`` does not apply.

Everything of a run goes to ``OUT/demo-YYYYmmdd-HHMMSS/``: ``summary.json``, the plots
``paths.png`` (and ``double_step.png``), the nodes' logs under ``logs/`` and the recording
under ``bag/``.

Exit status: 0 when every scenario succeeded, 1 when one failed, 2 on invalid options,
130 when interrupted.
"""

import argparse
import ctypes
from dataclasses import dataclass
import datetime
import importlib.util
import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Callable

import numpy as np

from mtc_planner.cli import demo_arm
from mtc_planner.core.arm import Arm
from mtc_planner.core.noise import NoiseConfig
from mtc_planner.core.targets import MOVEMENTS
from mtc_planner.ros.dds_env import clean_stale_shm, local_ros_env

__all__ = ['main', 'Demo', 'Child', 'SCENARIOS', 'ARM_SCENARIOS', 'plan_and_play',
           'plan_by_action', 'FOXGLOVE_LAYOUT', 'foxglove_line']

# Seconds allowed for each stage of stopping a child: after SIGINT, after SIGTERM.
_STOP_GRACE = (5.0, 3.0)
# PR_SET_PDEATHSIG: the kernel sends the child this signal when the demo process dies.
_PR_SET_PDEATHSIG = 1
#: The Foxglove layout of the recordings, in the repository (colcon installs it in share/).
FOXGLOVE_LAYOUT = Path(__file__).resolve().parents[2] / 'docs' / 'foxglove' / 'mtc_planner.json'


class DemoError(RuntimeError):
    """A stage of the demo failed; the message says which and why."""


def _die_with_parent():
    """Ask the kernel to SIGTERM this (child) process when its parent dies (Linux)."""
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


def _floats(values):
    """Return a ROS parameter literal of a float array (``[0.0, 9.81]``, never integers)."""
    return '[' + ', '.join(repr(float(v)) for v in values) + ']'


class Child:
    """
    A node process of the demo, with its log and an escalating stop.

    Parameters
    ----------
    name : str
        Label (also the log file's name).
    argv : list of str
        Command line.
    env : dict
        Environment.
    log_dir : pathlib.Path
        Folder of the log file.

    """

    def __init__(self, name, argv, env, log_dir):
        self.name = name
        self.log_path = Path(log_dir) / f'{name}.log'
        with open(self.log_path, 'wb') as log:
            # A session of its own: a Ctrl-C at the terminal reaches the demo only, which then
            # stops its children in order.
            self.popen = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT,
                                          stdin=subprocess.DEVNULL, start_new_session=True,
                                          preexec_fn=_die_with_parent)

    def running(self):
        """Return whether the process still runs."""
        return self.popen.poll() is None

    def tail(self, lines=15):
        """Return the last lines of the log."""
        try:
            text = self.log_path.read_text(errors='replace').splitlines()
        except OSError:
            return ''
        return '\n'.join(text[-lines:])

    def stop(self):
        """
        Stop with SIGINT, then SIGTERM, then SIGKILL; return (exit code, signal that worked).

        Returns
        -------
        tuple
            ``(returncode, 'SIGINT' | 'SIGTERM' | 'SIGKILL' | 'exited')``.

        """
        if not self.running():
            return self.popen.returncode, 'exited'
        for signum, grace in zip((signal.SIGINT, signal.SIGTERM), _STOP_GRACE):
            try:
                self.popen.send_signal(signum)
                return self.popen.wait(timeout=grace), signal.Signals(signum).name
            except subprocess.TimeoutExpired:
                continue
        self.popen.kill()
        return self.popen.wait(), 'SIGKILL'


class Demo:
    """
    The running system of one demo run: the processes, a node to talk to them, the run folder.

    Parameters
    ----------
    out_dir : pathlib.Path
        Folder of this run.
    timeout : float
        Bound of every wait, s.
    movement : mtc_planner.core.targets.Movement
        The movement the scenarios plan (its environment is the simulated plant's).
    params : ArmParams, optional
        The arm of every node (``--arm``); default: the nodes' own (Table 1).
    arm_file : str, optional
        Where `params` came from (for the summary).

    """

    def __init__(self, out_dir, timeout, movement, params=None, arm_file=None):
        self.out_dir = Path(out_dir)
        self.log_dir = self.out_dir / 'logs'
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.timeout = float(timeout)
        self.movement = movement
        self.env = local_ros_env()
        self.children = []
        self.context = None
        self.node = None
        self.executor = None
        self.bag_dir = None
        self.plan = None
        self.paths = {}
        self.sim_payload = movement.payload_mass
        # Sensor noise (rad, rad/s) and motor noise (per unit |z|) of learn_noisy.
        self.noise = (NOISE_SENSOR, NOISE_MOTOR)
        self._rollouts = None
        self._learning = None
        self.params = params
        self.arm_file = arm_file
        # Extra ROS arguments of each node: the arm of --arm.
        self.node_args = {} if params is None else demo_arm.node_arguments(params)

    # ------------------------------------------------------------------ processes
    def start(self, name, module, *ros_args):
        """Start ``python -m module`` with ROS arguments (and the node's arm) as a child."""
        argv = [sys.executable, '-m', module, '--ros-args', '-r', f'__node:={name}',
                *ros_args, *self.node_args.get(name, ())]
        child = Child(name, argv, self.env, self.log_dir)
        self.children.append(child)
        return child

    def start_system(self):
        """Start the nodes and connect a node of this process to their graph."""
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        m = self.movement
        if importlib.util.find_spec('mtc_planner.ros.recorder') is not None:
            self.bag_dir = self.out_dir / 'bag'
            self.start('recorder', 'mtc_planner.ros.recorder', '-p',
                       f'output_dir:={self.out_dir}', '-p', 'bag_name:=bag')
        self.start('planner', 'mtc_planner.ros.planner')
        if importlib.util.find_spec('mtc_planner.ros.ilc') is not None:
            self.start('ilc', 'mtc_planner.ros.ilc')
        self.start('arm_sim', 'mtc_planner.ros.arm_sim', '-p', 'real_time:=false',
                   '-p', f'gravity:={_floats(m.gravity)}',
                   '-p', f'payload_mass:={float(m.payload_mass)!r}',
                   '-p', f'spring.stiffness:={float(m.spring_stiffness)!r}',
                   '-p', f'spring.anchor:={_floats(m.spring_anchor)}')
        # This process joins the children's domain with the same discovery settings (rclpy
        # reads them from the environment).
        os.environ.update(self.env)
        os.environ.pop('ROS_LOCALHOST_ONLY', None)
        self.context = Context()
        # The demo handles Ctrl-C itself (KeyboardInterrupt), so that it can stop children.
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('mtc_demo', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, what, timeout=None):
        """Spin until `predicate()` is truthy and return it; DemoError after the timeout."""
        timeout = self.timeout if timeout is None else timeout
        deadline = time.monotonic() + timeout
        while True:
            value = predicate()
            if value:
                return value
            dead = [c for c in self.children if not c.running()]
            if dead:
                raise DemoError(f'waiting for {what}: {dead[0].name} exited with '
                                f'{dead[0].popen.returncode}:\n{dead[0].tail()}')
            if time.monotonic() > deadline:
                raise DemoError(f'waiting for {what}: nothing after {timeout} s')
            self.executor.spin_once(timeout_sec=0.02)

    def wait_ready(self, topics, timeout):
        """
        Wait until every node is on the graph, its services answer and `topics` are recorded.

        Parameters
        ----------
        topics : sequence of str
            Topics the recorder (if started) must have subscribed to.
        timeout : float
            Bound of each wait, s: the planner appears once its compiled kernels are loaded,
            which on a cold cache means compiling them.

        """
        from mtc_planner_msgs.action import PlanMovement
        from mtc_planner_msgs.srv import ResetArm
        from rclpy.action import ActionClient

        names = {c.name for c in self.children}
        self.spin_until(lambda: names <= {n for n, _ in
                                          self.node.get_node_names_and_namespaces()},
                        f'nodes {sorted(names)} on the graph', timeout)
        self.reset_client = self.node.create_client(ResetArm, 'reset')
        self.spin_until(self.reset_client.service_is_ready, 'the simulator\'s reset service',
                        timeout)
        self.plan_client = ActionClient(self.node, PlanMovement, 'plan_movement')
        self.spin_until(self.plan_client.server_is_ready, 'the planner\'s plan_movement action',
                        timeout)
        if self.bag_dir is not None:
            for topic in topics:
                resolved = self.node.resolve_topic_name(topic)
                self.spin_until(
                    lambda t=resolved: any(i.node_name == 'recorder' for i in
                                           self.node.get_subscriptions_info_by_topic(t)),
                    f'the recorder on {resolved}', timeout)

    def call(self, client, request, what):
        """Call a service and return its response (DemoError on timeout)."""
        self.spin_until(client.service_is_ready, f'the service for {what}')
        future = client.call_async(request)
        self.spin_until(future.done, what)
        return future.result()

    @property
    def started(self):
        """Return the names of the nodes started."""
        return {c.name for c in self.children}

    def plant_arm(self):
        """Return the simulated plant's model (the movement's environment, its payload)."""
        m = self.movement
        force = None
        if m.spring_stiffness > 0:
            from mtc_planner.core.forces import Spring
            force = Spring(m.spring_stiffness, m.spring_anchor)
        return Arm(self.params, gravity=m.gravity, payload_mass=self.sim_payload,
                   hand_force=force)

    # ------------------------------------------------------------------ the simulator
    def _rollout_endpoints(self):
        """Create, once, the endpoints that play a profile and hear how it went."""
        if self._rollouts is None:
            from mtc_planner_msgs.msg import RolloutStatus
            from rclpy.qos import QoSProfile, ReliabilityPolicy
            from trajectory_msgs.msg import JointTrajectory

            from mtc_planner.ros import convert

            reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
            got = {'executed': {}, 'status': {}}

            def on_executed(data):
                got['executed'].setdefault(convert.decode_joint_trajectory(data).frame_id,
                                           data)

            self.node.create_subscription(JointTrajectory, 'executed_trajectory', on_executed,
                                          reliable, raw=True)
            self.node.create_subscription(
                RolloutStatus, 'rollout_status',
                lambda msg: got['status'].setdefault(msg.rollout_id, msg), reliable)
            publisher = self.node.create_publisher(JointTrajectory, 'torque_profile', reliable)
            self._rollouts = (got, publisher)
        return self._rollouts

    def play(self, plan, rollout_id, payload=None):
        """
        Reset the simulator to the plan's initial state and play its torques.

        Returns
        -------
        samples : int
            joint_states published during the rollout.
        hand : ndarray, shape (N, 2)
            Executed hand path, m (the plant's kinematics).

        """
        from mtc_planner_msgs.msg import RolloutStatus
        from mtc_planner_msgs.srv import ResetArm

        from mtc_planner.ros import convert

        got, publisher = self._rollout_endpoints()
        # Matched by every subscriber on the graph (the simulator, the recorder, the learner).
        self.spin_until(lambda: 0 < self.node.count_subscribers('torque_profile')
                        <= publisher.get_subscription_count(), 'the simulator on torque_profile')
        for topic in ('executed_trajectory', 'rollout_status'):
            self.spin_until(lambda t=topic: self.node.count_publishers(t) > 0,
                            f'the simulator on {topic}')
        reset = self.call(self.reset_client, ResetArm.Request(
            position=plan.q[0].tolist(), velocity=[0.0] * plan.q.shape[1],
            effort=plan.z[0].tolist()),
            'the simulator reset')
        if not reset.success:
            raise DemoError(f'the simulator refused the reset: {reset.message}')
        publisher.publish(convert.encode_joint_trajectory(
            plan.t, plan.q, plan.qd, plan.qdd, plan.z, frame_id=rollout_id))
        self.spin_until(lambda: rollout_id in got['status'] and rollout_id in got['executed'],
                        f'the end of rollout {rollout_id}')
        status = got['status'][rollout_id]
        if status.status != RolloutStatus.STATUS_DONE:
            raise DemoError(f'rollout {rollout_id} did not finish: {status.message}')
        executed = convert.decode_joint_trajectory(got['executed'][rollout_id])
        return int(status.samples), self.plant_arm().forward_kinematics(executed.positions)

    def reconfigure_simulator(self, **parameters):
        """Set simulator parameters and apply them: deactivate, clean up, configure, activate."""
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        client = self.node.create_client(SetParameters, 'arm_sim/set_parameters')
        results = self.call(client, SetParameters.Request(parameters=[
            Parameter(name, value=value).to_parameter_msg()
            for name, value in parameters.items()]), 'the simulator parameters').results
        refused = [r.reason for r in results if not r.successful]
        if refused:
            raise DemoError(f'the simulator refused {parameters}: {refused}')
        change = self.node.create_client(ChangeState, 'arm_sim/change_state')
        for transition in (Transition.TRANSITION_DEACTIVATE, Transition.TRANSITION_CLEANUP,
                           Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE):
            if not self.call(change, ChangeState.Request(
                    transition=Transition(id=transition)), 'a simulator transition').success:
                raise DemoError(f'the simulator refused lifecycle transition {transition}')
        self.sim_payload = parameters.get('payload_mass', self.sim_payload)
        self.spin_until(self.reset_client.service_is_ready, 'the reconfigured simulator')

    # ------------------------------------------------------------------ the learner
    def learn(self, goal_id, measurement_noise=(), require_convergence=True, timeout=None,
              request=None):
        """
        Have the learning controller learn the movement; return its figures.

        The goal is ``request`` (a PlanRequest with id `goal_id`), by default the movement's.
        ``measurement_noise`` (rad, rad/s) goes in the goal; without
        ``require_convergence`` a run that ends noise-limited is reported, not an error.
        ``timeout`` (s) bounds the run (default: the demo's timeout).

        Returns
        -------
        dict
            ``iterations``, ``rollouts``, ``wall_time`` (s), ``terminal_error`` (m),
            ``cost_torque_change``, and the learned movement's ``t`` (N,) and ``hand`` (N, 2).

        """
        from mtc_planner_msgs.msg import IlcIteration
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from trajectory_msgs.msg import JointTrajectory

        from mtc_planner.ros import convert

        if self._learning is None:
            reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
            got = {'iterations': [], 'learned': {}}
            self.node.create_subscription(IlcIteration, 'ilc_iteration',
                                          got['iterations'].append, reliable)
            self.node.create_subscription(
                JointTrajectory, 'learned_trajectory',
                lambda msg: got['learned'].__setitem__(msg.header.frame_id, msg),
                QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL))
            from mtc_planner_msgs.msg import PlanRequest
            publisher = self.node.create_publisher(PlanRequest, 'ilc_goal', reliable)
            self._learning = (got, publisher)
        got, publisher = self._learning
        self.spin_until(lambda: publisher.get_subscription_count() > 0,
                        'the learning controller on ilc_goal')
        self.spin_until(lambda: self.node.count_publishers('ilc_iteration') > 0,
                        'the learning controller on ilc_iteration')
        request = _request(self.movement, goal_id) if request is None else request
        request.measurement_noise = [float(v) for v in measurement_noise]
        publisher.publish(request)

        def final():
            return next((i for i in got['iterations'] if i.goal_id == goal_id
                         and i.state != IlcIteration.STATE_RUNNING), None)

        last = self.spin_until(final, f'the learning controller to finish {goal_id}', timeout)
        if last.state != IlcIteration.STATE_CONVERGED and (
                require_convergence or 'under the stated noise' not in last.message):
            raise DemoError(f'learning {goal_id} did not converge: {last.message}')
        learned = self.spin_until(lambda: got['learned'].get(goal_id),
                                  f'the learned trajectory of {goal_id}')
        arrays = convert.trajectory_arrays(learned)
        return {'iterations': int(last.iteration), 'rollouts': int(last.rollouts),
                'wall_time': float(last.wall_time),
                'terminal_error': float(last.terminal_position_error),
                'cost_torque_change': float(last.cost_torque_change), 't': arrays.t,
                'converged': last.state == IlcIteration.STATE_CONVERGED,
                'message': last.message, 'effort': arrays.effort,
                'hand': self.plant_arm().forward_kinematics(arrays.positions)}

    # ------------------------------------------------------------------ stopping
    def stop(self):
        """Finish the recording and stop every child; return {name: (code, signal)}."""
        import rclpy

        if self.node is not None and self.bag_dir is not None and self.children[0].running():
            from std_srvs.srv import Trigger
            client = self.node.create_client(Trigger, 'stop_recording')
            try:
                if client.wait_for_service(timeout_sec=2.0):
                    future = client.call_async(Trigger.Request())
                    deadline = time.monotonic() + 5.0
                    while not future.done() and time.monotonic() < deadline:
                        self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: B902 - stopping must go on whatever the recorder does
                pass
        if self.executor is not None:
            self.executor.shutdown()
        if self.node is not None:
            self.node.destroy_node()
        if self.context is not None:
            rclpy.try_shutdown(context=self.context)
        stopped = {}
        # Reverse start order: the recorder, started first, sees every other node's end.
        for child in reversed(self.children):
            stopped[child.name] = child.stop()
        if any(how == 'SIGKILL' for _, how in stopped.values()):
            clean_stale_shm()
        return stopped


# ============================================================================ scenarios
def _plot_paths(path, paths, title):
    """Draw hand paths and speeds: `paths` maps a label to (t (N,), hand (N, 2), style)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 4.5))
    for label, (t, hand, style) in paths.items():
        ax.plot(hand[:, 0], hand[:, 1], style, lw=1.5, label=label)
        speed = np.linalg.norm(np.gradient(hand, t, axis=0), axis=1)
        ax2.plot(t, speed, style, lw=1.5, label=label)
    ax.set_aspect('equal', adjustable='datalim')
    ax.set(xlabel='X (m)', ylabel='Y (m)', title=title)
    ax.legend(fontsize=8)
    ax2.set(xlabel='t (s)', ylabel='hand speed (m/s)', title='speed')
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _request(movement, request_id, model='min-torque-change'):
    """Return the PlanRequest of a movement of :data:`MOVEMENTS`."""
    from geometry_msgs.msg import Point
    from mtc_planner_msgs.msg import PlanRequest

    m = movement
    msg = PlanRequest(request_id=request_id, model=model, duration=m.duration, elbow=m.elbow,
                      payload_mass=m.payload_mass, spring_stiffness=m.spring_stiffness)
    msg.start.x, msg.start.y = m.start
    msg.goal.x, msg.goal.y = m.goal
    msg.via_points = [Point(x=x, y=y) for x, y in m.via]
    msg.gravity.x, msg.gravity.y = m.gravity
    msg.spring_anchor.x, msg.spring_anchor.y = m.spring_anchor
    return msg


def _movement_lines(m):
    return [f'movement     {m.name}: {m.description}',
            f'             ({m.start[0]:.3f}, {m.start[1]:.3f}) m -> '
            f'({m.goal[0]:.3f}, {m.goal[1]:.3f}) m in {m.duration:g} s']


def plan_by_action(demo, request):
    """Plan a PlanRequest with the planner's ``plan_movement`` action; return the outcome."""
    from mtc_planner_msgs.action import PlanMovement

    from mtc_planner.ros import convert

    goal_future = demo.plan_client.send_goal_async(PlanMovement.Goal(request=request))
    goal = demo.spin_until(lambda: goal_future.done() and goal_future.result(),
                           'the planner to accept the goal')
    result_future = goal.get_result_async()
    demo.spin_until(result_future.done, 'the plan')
    plan = convert.outcome_from_msg(result_future.result().result.result)
    if not plan.ok:
        raise DemoError(f'planning failed ({convert.STATUS_NAMES.get(plan.status)}): '
                        f'{plan.message}')
    return plan


def plan_and_play(demo):
    """
    Plan a minimum torque-change movement and play its torques on the simulator.

    The plan is kept in ``demo.plan`` for the scenarios that follow.

    Returns
    -------
    dict
        C_T, solve time, final hand error and the largest planned-to-executed hand-path
        distance (m), and the summary lines.

    """
    m = demo.movement
    plan = plan_by_action(demo, _request(m, f'demo-{m.name}'))
    demo.plan = plan
    samples, hand = demo.play(plan, f'demo-{m.name}-rollout')
    deviation = float(np.max(np.linalg.norm(hand - plan.hand[:hand.shape[0]], axis=1)))
    final_error = float(np.linalg.norm(hand[-1] - np.asarray(m.goal)))
    demo.paths['planned (min torque change)'] = (plan.t, plan.hand, 'k-')
    demo.paths['played on the simulator'] = (plan.t[:hand.shape[0]], hand, 'r--')
    return {
        'scenario': 'plan_and_play', 'movement': m.name, 'cost_torque_change':
        plan.cost_torque_change, 'solve_time': plan.solve_time, 'iterations': plan.iterations,
        'samples': samples, 'final_hand_error': final_error, 'max_path_deviation': deviation,
        'lines': _movement_lines(m) + [
            f'C_T          {plan.cost_torque_change:.6g} N^2 m^2/s (planned in '
            f'{1e3 * plan.solve_time:.1f} ms, {plan.iterations} iterations)',
            f'final error  {1e3 * final_error:.4f} mm from the goal after playing the plan on '
            f'the simulator ({samples} samples); path within {1e3 * deviation:.4f} mm of it'],
    }


def learn(demo):
    """
    Learn the movement on the simulated arm with the learning controller (same plant).

    Returns
    -------
    dict
        Iterations, rollouts, wall time, terminal error and the largest distance between the
        learned and the planned hand paths (m), and the summary lines.

    """
    run = demo.learn(f'demo-{demo.movement.name}-learn')
    learned = run['hand']
    deviation = float(np.max(np.linalg.norm(
        learned - demo.plan.hand[:learned.shape[0]], axis=1)))
    demo.paths['learned on the simulator'] = (run['t'], learned, 'b:')
    return {
        'scenario': 'learn', **_figures(run),
        'max_distance_to_plan': deviation,
        'lines': [f'learned      in {run["iterations"]} iterations, {run["rollouts"]} rollouts, '
                  f'{run["wall_time"]:.1f} s: {1e3 * run["terminal_error"]:.4f} mm from the '
                  f'goal; path within {1e3 * deviation:.3f} mm of the plan'],
    }


#: Extra payload of the plant in :func:`learn_unknown_payload`, unknown to planner and learner.
EXTRA_PAYLOAD = 0.5


def learn_unknown_payload(demo):
    """
    Give the simulated arm a payload the models do not know, then play and learn the movement.

    The planned torques, played open loop, miss the goal; the learning controller reaches it
    on the heavier plant without a model of it.

    Returns
    -------
    dict
        The open-loop miss and the learned terminal error (m), iterations, rollouts, wall time
        and the summary lines.

    """
    m = demo.movement
    payload = m.payload_mass + EXTRA_PAYLOAD
    demo.reconfigure_simulator(payload_mass=payload)
    _, hand = demo.play(demo.plan, f'demo-{m.name}-payload-open-loop', payload=payload)
    miss = float(np.linalg.norm(hand[-1] - np.asarray(m.goal)))
    run = demo.learn(f'demo-{m.name}-payload-learn')
    demo.paths[f'plan played with +{EXTRA_PAYLOAD:g} kg'] = (
        demo.plan.t[:hand.shape[0]], hand, 'm-.')
    demo.paths[f'learned with +{EXTRA_PAYLOAD:g} kg'] = (run['t'], run['hand'], 'g:')
    return {
        'scenario': 'learn_unknown_payload', 'extra_payload': EXTRA_PAYLOAD,
        'open_loop_final_error': miss,
        **_figures(run),
        'lines': [f'payload      +{EXTRA_PAYLOAD:g} kg on the simulated arm only: the plan misses '
                  f'the goal by {1e3 * miss:.2f} mm; learned in {run["iterations"]} '
                  f'iterations ({run["rollouts"]} rollouts, {run["wall_time"]:.1f} s) to '
                  f'{1e3 * run["terminal_error"]:.4f} mm'],
    }


#: Noise of the simulated arm in :func:`learn_noisy`: sensor (rad and rad/s) and motor noise
#: (standard deviation per unit |z|, after Harris & Wolpert 1998).
NOISE_SENSOR = 1e-4
NOISE_MOTOR = 0.01
# The noisy run takes about 300 rollouts, 40 times the noise-free one: its timeout in units
# of the demo's timeout.
NOISY_RUN_TIMEOUTS = 10


def _figures(run):
    return {k: v for k, v in run.items() if k not in ('t', 'hand', 'effort')}


def learn_noisy(demo):
    """
    Learn the movement on a noisy simulated arm, stating the noise level in the goal.

    Returns
    -------
    dict
        The noise, the terminal error measured under it and its standard error (m), the
        terminal error and path deviation of the learned command played on the noise-free
        model (m), iterations, rollouts, and the summary lines.

    """
    from mtc_planner.core.plant import simulate

    m = demo.movement
    sensor, motor = demo.noise
    demo.reconfigure_simulator(**{'payload_mass': m.payload_mass,
                                  'noise.position': float(sensor),
                                  'noise.velocity': float(sensor),
                                  'noise.torque_fraction': float(motor)})
    try:
        run = demo.learn(f'demo-{m.name}-noisy-learn', measurement_noise=[sensor],
                         require_convergence=False, timeout=NOISY_RUN_TIMEOUTS * demo.timeout)
    finally:
        demo.reconfigure_simulator(**{'noise.position': 0.0, 'noise.velocity': 0.0,
                                      'noise.torque_fraction': 0.0})
    arm = demo.plant_arm()
    q0 = demo.plan.q[0]
    x0 = np.r_[q0, np.zeros(q0.size), run['effort'][0]]
    played = arm.forward_kinematics(simulate(arm, x0, run['t'], run['effort']).states[:, :2])
    clean = float(np.linalg.norm(played[-1] - np.asarray(m.goal)))
    deviation = float(np.max(np.linalg.norm(played - demo.plan.hand[:played.shape[0]],
                                            axis=1)))
    demo.paths['learned on the noisy arm'] = (run['t'], played, 'c--')
    verdict = 'converged' if run['converged'] else 'noise-limited'
    return {
        'scenario': 'learn_noisy', 'sensor_noise': sensor, 'motor_noise': motor,
        'noise_free_terminal_error': clean, 'noise_free_max_distance_to_plan': deviation,
        **_figures(run),
        'lines': [f'noisy arm    sensor {sensor:g} rad, rad/s, motor {100 * motor:g} '
                  f'% of |z|: {verdict} in {run["iterations"]} iterations '
                  f'({run["rollouts"]} rollouts); measured {1e3 * run["terminal_error"]:.3f} '
                  f'mm from the goal; played on the noise-free arm {1e3 * clean:.3f} mm, path '
                  f'within {1e3 * deviation:.3f} mm of the plan']}


#: Double step: the first target and the second (m), and when the target jumps (s into the
#: first movement).
DOUBLE_STEP = ((-0.1, 0.32), (0.1, 0.42), 0.1)
#: The planner's goal.lead in the double step, s.
DOUBLE_STEP_LEAD = 0.15
#: Tries of a double step whose profile the simulator refused (a plan late on a loaded machine).
DOUBLE_STEP_ATTEMPTS = 3


class _GoalStream:
    """The demo's side of the planner's goal topic: goals, answers, rollouts, arm time."""

    def __init__(self, demo):
        from geometry_msgs.msg import PointStamped
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        from mtc_planner_msgs.msg import PlanResult
        from mtc_planner.ros import convert

        got, _ = demo._rollout_endpoints()
        self.demo, self.got, self.sent, self.results = demo, got, 0, {}
        self.latest = None   # (stamp ns, DDS source timestamp ns) of the newest sample
        reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        demo.node.create_subscription(
            PlanResult, 'plan_result', lambda d: (lambda o: self.results.setdefault(
                o.request_id, o))(convert.decode_plan_result(d)), reliable, raw=True)
        demo.node.create_subscription(
            JointState, 'joint_states', lambda d, info: setattr(self, 'latest', (
                convert.decode_joint_state(d).stamp_ns, info['source_timestamp'])),
            reliable, raw=True)
        self.pub = demo.node.create_publisher(PointStamped, 'goal', 10)
        self._point = PointStamped
        demo.spin_until(lambda: self.pub.get_subscription_count() > 0, 'the planner on goal')
        if demo.bag_dir is not None:
            # The recorder subscribes to a topic once it has a publisher: this one.
            resolved = demo.node.resolve_topic_name('goal')
            demo.spin_until(lambda: any(i.node_name == 'recorder' for i in
                                        demo.node.get_subscriptions_info_by_topic(resolved)),
                            'the recorder on goal')

    def arm_time_ns(self):
        """Return the arm's time now (a real-time simulator), ns, or 0 before any sample."""
        if self.latest is None:
            return 0
        return self.latest[0] + max(0, time.time_ns() - self.latest[1])

    def send(self, point):
        """Publish a goal; return the id the planner gives it."""
        msg = self._point()
        msg.point.x, msg.point.y = point
        self.pub.publish(msg)
        self.sent += 1
        return f'goal-{self.sent}'

    def planned(self, goal_id):
        """Return the goal's answer (DemoError if it was not planned)."""
        from mtc_planner.ros import convert

        result = self.demo.spin_until(lambda: self.results.get(goal_id),
                                      f'the answer to {goal_id}')
        if not result.ok:
            raise DemoError(f'{goal_id} not planned ({convert.STATUS_NAMES.get(result.status)}):'
                            f' {result.message}')
        return result

    def record(self, goal_id):
        """
        Return the rollout's status and its executed (t from its start, states) record.

        A profile the simulator refused (its hand-over already past: a plan late on a loaded
        machine) has no record: :class:`_Refused` is raised with the simulator's reason.
        """
        from mtc_planner_msgs.msg import RolloutStatus

        from mtc_planner.ros import convert

        def ended():
            status = self.got['status'].get(goal_id)
            return status is not None and (status.status == RolloutStatus.STATUS_REJECTED
                                           or goal_id in self.got['executed'])

        self.demo.spin_until(ended, f'the end of {goal_id}')
        status = self.got['status'][goal_id]
        if status.status == RolloutStatus.STATUS_REJECTED:
            raise _Refused(f'{goal_id}: {status.message}')
        executed = convert.decode_joint_trajectory(self.got['executed'][goal_id])
        start = executed.stamp[0] * 10**9 + executed.stamp[1]
        return status, start, executed


class _Refused(Exception):
    """The simulator refused a goal's profile (its hand-over had passed)."""


def _set_planner(demo, **parameters):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    client = demo.node.create_client(SetParameters, 'planner/set_parameters')
    results = demo.call(client, SetParameters.Request(parameters=[
        Parameter(name, value=value).to_parameter_msg()
        for name, value in parameters.items()]), 'the planner parameters').results
    if not all(r.successful for r in results):
        raise DemoError(f'the planner refused {parameters}: {[r.reason for r in results]}')


def double_step(demo):
    """
    Jump the target mid-movement on the ``goal`` topic, with each model; never a reset.

    Returns
    -------
    dict
        Per model: the hand-over time after the jump (s), the final hand error (m), the
        largest joint acceleration between 1 ms samples (rad/s^2) and the largest torque
        step (N m) of the executed movement; the summary lines.

    """
    from mtc_planner_msgs.msg import RolloutStatus

    first_goal, second_goal, jump_at = DOUBLE_STEP
    demo.reconfigure_simulator(real_time=True, gravity=[0.0, 0.0], payload_mass=0.0,
                               **{'spring.stiffness': 0.0})
    stream = _GoalStream(demo)
    demo.spin_until(lambda: stream.latest is not None, 'the real-time arm\'s joint_states')
    paths, out, lines = {}, {}, []
    # Both models start from the simulator's initial posture: the arm is brought back there
    # by a goal, not a reset.
    home = Arm().forward_kinematics(np.array([0.5, 1.7]))

    def one_double_step(k):
        if k:
            back = stream.send(home)
            stream.planned(back)
            stream.record(back)
        first = stream.send(first_goal)
        start = stream.planned(first).start_stamp
        start_ns = start[0] * 10**9 + start[1]
        demo.spin_until(lambda: stream.arm_time_ns() >= start_ns + int(jump_at * 1e9),
                        f'{jump_at} s into {first}')
        jumped_ns = stream.arm_time_ns()
        second = stream.send(second_goal)
        stream.planned(second)
        return second, start_ns, jumped_ns, stream.record(first), stream.record(second)

    for k, (model, style) in enumerate((('min-torque-change', 'k-'), ('min-jerk', 'b--'))):
        # The demo shares two cores with its four nodes and the recorder: a lead of 150 ms
        # (the goal-stream tests' margin) instead of the planner's 60 ms default keeps a plan
        # from missing its hand-over when the machine is loaded (seen in one run of three).
        # A plan late all the same is refused by the simulator, and the arm goes on: the
        # double step is then tried again, from the start posture (once in a fresh-clone run
        # a profile reached the simulator 76 ms after its plan was ready).
        _set_planner(demo, model=model, **{'goal.lead': DOUBLE_STEP_LEAD})
        for attempt in range(DOUBLE_STEP_ATTEMPTS):
            try:
                second, start_ns, jumped_ns, (status1, t1, rec1), (status2, t2, rec2) = \
                    one_double_step(k or attempt)
                break
            except _Refused as refused:
                if attempt + 1 == DOUBLE_STEP_ATTEMPTS:
                    raise DemoError(f'the simulator refused {refused} ({DOUBLE_STEP_ATTEMPTS} '
                                    'attempts)') from None
                print(f'mtc-demo: double step ({model}): the simulator refused {refused}; '
                      'trying again', flush=True)
        if status2.status != RolloutStatus.STATUS_DONE:
            raise DemoError(f'{second} did not finish: {status2.message}')
        t = np.concatenate([(t1 - start_ns) / 1e9 + rec1.t, (t2 - start_ns) / 1e9 + rec2.t])
        q = np.vstack([rec1.positions, rec2.positions])
        qd = np.vstack([rec1.velocities, rec2.velocities])
        z = np.vstack([rec1.effort, rec2.effort])
        # The hand-over sample is in both records: keep one.
        keep = np.r_[np.diff(t) > 0, True]
        t, q, qd, z = t[keep], q[keep], qd[keep], z[keep]
        hand = Arm().forward_kinematics(q)
        accel = float(np.max(np.abs(np.diff(qd, axis=0)) / np.diff(t)[:, None]))
        torque_step = float(np.max(np.abs(np.diff(z, axis=0))))
        error = float(np.linalg.norm(hand[-1] - np.asarray(second_goal)))
        lag = (t2 - jumped_ns) / 1e9
        paths[f'{model} (hand-over {1e3 * (t2 - start_ns) / 1e9:.0f} ms)'] = (t, hand, style)
        out[model] = {'handover_after_jump_s': lag, 'final_hand_error': error,
                      'max_joint_acceleration': accel, 'max_torque_step': torque_step,
                      'first_rollout': status1.message}
        lines.append(f'double step  {model}: target jumped {1e3 * jump_at:.0f} ms into the '
                     f'movement, taken over {1e3 * lag:.0f} ms later; hand '
                     f'{1e3 * error:.4f} mm from the new goal, joint acceleration <= '
                     f'{accel:.1f} rad/s^2, torque steps <= {torque_step:.4f} N m')
    plot = demo.out_dir / 'double_step.png'
    _plot_paths(plot, paths, 'double step: target jumps mid-movement')
    lines.append(f'             paths and speeds in {plot}')
    return {'scenario': 'double_step', 'jump_at': jump_at, 'targets': [first_goal, second_goal],
            'models': out, 'plot': str(plot), 'lines': lines}


@dataclass(frozen=True)
class Scenario:
    """A step of the demo: `run(demo)` returns its summary dict; `needs` names its nodes."""

    name: str
    run: Callable
    needs: tuple = ('planner', 'arm_sim')


#: The demo, in order. A scenario whose nodes are not installed is skipped (and said so).
SCENARIOS = (
    Scenario('plan_and_play', plan_and_play),
    Scenario('learn', learn, ('planner', 'arm_sim', 'ilc')),
    Scenario('learn_unknown_payload', learn_unknown_payload, ('planner', 'arm_sim', 'ilc')),
    Scenario('learn_noisy', learn_noisy, ('planner', 'arm_sim', 'ilc')),
    Scenario('double_step', double_step),
)
#: The demo of ``--arm FILE`` (:mod:`mtc_planner.cli.demo_arm`), in order.
ARM_SCENARIOS = (
    Scenario('arm_plan_and_play', demo_arm.plan_and_play),
    Scenario('arm_learn', demo_arm.learn, ('planner', 'arm_sim', 'ilc')),
)
#: Topics every scenario relies on the recorder to have before it starts.
RECORDED_TOPICS = ('plan_result', 'joint_states', 'torque_profile', 'executed_trajectory',
                   'rollout_status')


def _summary_lines(summary):
    lines = []
    for item in summary['scenarios']:
        lines += item['lines']
    lines += [f'skipped      {name} ({why})' for name, why in summary['skipped'].items()]
    lines.append(f"plot         {summary['plot']}")
    lines.append(f"recording    {summary['recording'] or 'none (no recorder installed)'}")
    if summary.get('foxglove'):
        lines.append(f"foxglove     {summary['foxglove']}")
    lines.append(f"run folder   {summary['out_dir']}")
    return lines


def foxglove_line(bag_dir):
    """Return how to open the recording in `bag_dir` with the project's Foxglove layout."""
    mcaps = sorted(Path(bag_dir).glob('*.mcap'))
    target = mcaps[0] if mcaps else Path(bag_dir)
    layout = FOXGLOVE_LAYOUT
    if not layout.exists():
        try:
            from ament_index_python.packages import get_package_share_directory
            layout = Path(get_package_share_directory('mtc_planner')) / 'foxglove' / \
                layout.name
        except (ImportError, LookupError, ValueError):
            pass
    return (f'open {target} in Foxglove (Open local file) and import the layout '
            f'{layout} (Layouts > Import from file)')


def build_parser():
    """Return the argument parser of ``mtc-demo``."""
    parser = argparse.ArgumentParser(prog='mtc-demo', description=__doc__.splitlines()[1])
    parser.add_argument('--out', default='runs', metavar='DIR',
                        help='folder for the run folders (default: runs)')
    parser.add_argument('--movement', choices=sorted(MOVEMENTS),
                        help='movement of Uno et al. (1989) to plan (default: fig3f, T4 -> T6)')
    parser.add_argument('--arm', metavar='PARAMS.yaml',
                        help='run the demo on this arm (the file of mtc-plan --arm, any number '
                             'of links; e.g. config/arm_three_link.yaml): its own scenarios, '
                             'in the free plane')
    parser.add_argument('--timeout', type=float, default=60.0, metavar='S',
                        help='bound of every wait, s (default 60)')
    parser.add_argument('--startup-timeout', type=float, default=300.0, metavar='S',
                        help='bound of the wait for the nodes to come up, s (default 300: a '
                             'first run compiles the solver kernels)')
    parser.add_argument('--sensor-noise', type=float, default=NOISE_SENSOR, metavar='SIGMA',
                        help='learn_noisy: std of the simulated arm\'s measured angles (rad) '
                             f'and velocities (rad/s) (default {NOISE_SENSOR:g})')
    parser.add_argument('--motor-noise', type=float, default=NOISE_MOTOR, metavar='FRACTION',
                        help='learn_noisy: motor noise std per unit |z| (default '
                             f'{NOISE_MOTOR:g})')
    parser.add_argument('--scenario', action='append',
                        choices=[s.name for s in SCENARIOS + ARM_SCENARIOS],
                        help='run only this scenario (repeat for several; default: all, in '
                             'order)')
    return parser


class _Terminated(Exception):
    """SIGTERM received."""


def _on_sigterm(signum, frame):
    raise _Terminated()


def main(argv=None):
    """Run the demo; return the exit status (see the module docstring)."""
    args = build_parser().parse_args(argv)
    for name in ('timeout', 'startup_timeout'):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            sys.stderr.write(f'mtc-demo: error: --{name.replace("_", "-")} must be positive, '
                             f'got {value}\n')
            return 2
    for option, field, value in (('--sensor-noise', 'position', args.sensor_noise),
                                 ('--motor-noise', 'torque_fraction', args.motor_noise)):
        try:
            NoiseConfig(**{field: value}).resolved(2)
        except ValueError as error:
            sys.stderr.write(f'mtc-demo: error: {option}: {error}\n')
            return 2
    params = None
    scenarios = SCENARIOS
    if args.arm is not None:
        from mtc_planner.cli.plan import UsageError, load_arm_params
        try:
            params = load_arm_params(args.arm)
        except UsageError as error:
            sys.stderr.write(f'mtc-demo: error: {error}\n')
            return 2
        if args.movement is not None:
            sys.stderr.write('mtc-demo: error: argument --movement: not allowed with --arm '
                             '(the arm demo has its own movement)\n')
            return 2
        scenarios = ARM_SCENARIOS
    wrong = sorted(set(args.scenario or ()) - {s.name for s in scenarios})
    if wrong:
        sys.stderr.write(f'mtc-demo: error: argument --scenario: {", ".join(wrong)} '
                         f'{"needs" if params is None else "is not run with"} --arm\n')
        return 2
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    out_dir = Path(args.out).resolve() / f'demo-{stamp}'
    suffix = 1
    while out_dir.exists():
        out_dir = out_dir.with_name(f'demo-{stamp}_{suffix}')
        suffix += 1
    # Ctrl-C stops the demo and its children even when a shell started it with SIGINT
    # ignored (a background job).
    from mtc_planner.ros.runner import stop_on_sigint
    stop_on_sigint()
    previous_term = signal.signal(signal.SIGTERM, _on_sigterm)
    demo = Demo(out_dir, args.timeout, MOVEMENTS[args.movement or 'fig3f'], params, args.arm)
    demo.noise = (args.sensor_noise, args.motor_noise)
    status, summary = 1, {'out_dir': str(out_dir), 'scenarios': [], 'skipped': {},
                          'recording': None, 'plot': None}
    plot = out_dir / 'paths.png'
    print(f'mtc-demo: starting the nodes (logs in {demo.log_dir})', flush=True)
    try:
        demo.start_system()
        print(f'mtc-demo: started {", ".join(c.name for c in demo.children)}; waiting for '
              'them on the ROS graph', flush=True)
        demo.wait_ready(RECORDED_TOPICS, args.startup_timeout)
        for scenario in scenarios:
            if args.scenario and scenario.name not in args.scenario:
                continue
            missing = sorted(set(scenario.needs) - demo.started)
            if missing:
                summary['skipped'][scenario.name] = f'needs {", ".join(missing)}'
                continue
            print(f'mtc-demo: scenario {scenario.name}', flush=True)
            summary['scenarios'].append(scenario.run(demo))
        if demo.paths:
            title = demo.movement.name if params is None else f'{params.n}-link arm'
            _plot_paths(plot, demo.paths, f'{title}: hand paths')
            summary['plot'] = str(plot)
        status = 0
    except DemoError as error:
        sys.stderr.write(f'mtc-demo: error: {error}\n')
    except (KeyboardInterrupt, _Terminated):
        sys.stderr.write('mtc-demo: interrupted; stopping the nodes\n')
        status = 130
    finally:
        stopped = demo.stop()
        signal.signal(signal.SIGTERM, previous_term)
    pids = {c.name: c.popen.pid for c in demo.children}
    summary['stopped'] = {name: {'returncode': code, 'by': how, 'pid': pids[name]}
                          for name, (code, how) in stopped.items()}
    if demo.bag_dir is not None and demo.bag_dir.exists():
        summary['recording'] = str(demo.bag_dir)
        summary['foxglove'] = foxglove_line(demo.bag_dir)
    with open(out_dir / 'summary.json', 'w', encoding='utf-8') as f:
        json.dump(summary, f, indent=2)
    if status == 0:
        print('\n'.join(_summary_lines(summary)))
    unclean = {n: s for n, s in summary['stopped'].items()
               if s['returncode'] != 0 or s['by'] in ('SIGTERM', 'SIGKILL')}
    if unclean and status == 0:
        sys.stderr.write(f'mtc-demo: some nodes did not stop cleanly: {unclean}\n')
        status = 1
    return status


if __name__ == '__main__':
    sys.exit(main())
