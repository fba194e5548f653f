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
(the running system) returning its summary lines and figures. The first one plans a minimum
torque-change movement (``plan_movement`` action), plays the planned torques on the simulator
from the planned initial state, and compares the planned and executed hand paths.

Everything of a run goes to ``OUT/demo-YYYYmmdd-HHMMSS/``: ``summary.json``, the plot
``paths.png``, the nodes' logs under ``logs/`` and the recording under ``bag/``.

Exit status: 0 when every scenario succeeded, 1 when one failed, 2 on invalid options,
130 when interrupted.
"""

import argparse
import ctypes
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

import numpy as np

from mtc_planner.core.arm import Arm
from mtc_planner.core.targets import MOVEMENTS
from mtc_planner.ros.dds_env import clean_stale_shm, local_ros_env

__all__ = ['main', 'Demo', 'Child', 'SCENARIOS', 'plan_and_play']

# Seconds allowed for each stage of stopping a child: after SIGINT, after SIGTERM.
_STOP_GRACE = (5.0, 3.0)
# PR_SET_PDEATHSIG: the kernel sends the child this signal when the demo process dies.
_PR_SET_PDEATHSIG = 1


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
        The movement the scenarios plan.

    """

    def __init__(self, out_dir, timeout, movement):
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

    # ------------------------------------------------------------------ processes
    def start(self, name, module, *ros_args):
        """Start ``python -m module`` with ROS arguments as a child; return it."""
        argv = [sys.executable, '-m', module, '--ros-args', '-r', f'__node:={name}',
                *ros_args]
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

    def spin_until(self, predicate, what):
        """Spin until `predicate()` is truthy and return it; DemoError after the timeout."""
        deadline = time.monotonic() + self.timeout
        while True:
            value = predicate()
            if value:
                return value
            dead = [c for c in self.children if not c.running()]
            if dead:
                raise DemoError(f'waiting for {what}: {dead[0].name} exited with '
                                f'{dead[0].popen.returncode}:\n{dead[0].tail()}')
            if time.monotonic() > deadline:
                raise DemoError(f'waiting for {what}: nothing after {self.timeout} s')
            self.executor.spin_once(timeout_sec=0.02)

    def wait_ready(self, topics):
        """Wait until every node is on the graph, its services answer and `topics` are recorded."""
        from mtc_planner_msgs.action import PlanMovement
        from mtc_planner_msgs.srv import ResetArm
        from rclpy.action import ActionClient

        names = {c.name for c in self.children}
        self.spin_until(lambda: names <= {n for n, _ in
                                          self.node.get_node_names_and_namespaces()},
                        f'nodes {sorted(names)} on the graph')
        self.reset_client = self.node.create_client(ResetArm, 'reset')
        self.spin_until(self.reset_client.service_is_ready, 'the simulator\'s reset service')
        self.plan_client = ActionClient(self.node, PlanMovement, 'plan_movement')
        self.spin_until(self.plan_client.server_is_ready, 'the planner\'s plan_movement action')
        if self.bag_dir is not None:
            for topic in topics:
                resolved = self.node.resolve_topic_name(topic)
                self.spin_until(
                    lambda t=resolved: any(i.node_name == 'recorder' for i in
                                           self.node.get_subscriptions_info_by_topic(t)),
                    f'the recorder on {resolved}')

    def call(self, client, request, what):
        """Call a service and return its response (DemoError on timeout)."""
        future = client.call_async(request)
        self.spin_until(future.done, what)
        return future.result()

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
def _plot_paths(path, planned, executed, title):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 4.5))
    ax.plot(planned['hand'][:, 0], planned['hand'][:, 1], 'k-', lw=2, label='planned')
    ax.plot(executed['hand'][:, 0], executed['hand'][:, 1], 'r--', lw=1, label='executed')
    ax.set_aspect('equal', adjustable='datalim')
    ax.set(xlabel='X (m)', ylabel='Y (m)', title=title)
    ax.legend(fontsize=8)
    for data, style, label in ((planned, 'k-', 'planned'), (executed, 'r--', 'executed')):
        speed = np.linalg.norm(np.gradient(data['hand'], data['t'], axis=0), axis=1)
        ax2.plot(data['t'], speed, style, label=label)
    ax2.set(xlabel='t (s)', ylabel='hand speed (m/s)', title='speed')
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plan_and_play(demo):
    """
    Plan a minimum torque-change movement and play its torques on the simulator.

    Returns
    -------
    dict
        The scenario's figures: movement, C_T, solve time, final hand error and the largest
        planned-to-executed hand-path distance (m), the plot's path.

    """
    from geometry_msgs.msg import Point
    from mtc_planner_msgs.action import PlanMovement
    from mtc_planner_msgs.msg import PlanRequest, RolloutStatus
    from mtc_planner_msgs.srv import ResetArm
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from trajectory_msgs.msg import JointTrajectory

    from mtc_planner.ros import convert

    m = demo.movement
    request = PlanRequest(request_id=f'demo-{m.name}', model=PlanRequest.MODEL_MIN_TORQUE_CHANGE,
                          duration=m.duration, elbow=m.elbow, payload_mass=m.payload_mass,
                          spring_stiffness=m.spring_stiffness)
    request.start.x, request.start.y = m.start
    request.goal.x, request.goal.y = m.goal
    request.via_points = [Point(x=x, y=y) for x, y in m.via]
    request.gravity.x, request.gravity.y = m.gravity
    request.spring_anchor.x, request.spring_anchor.y = m.spring_anchor
    goal_future = demo.plan_client.send_goal_async(PlanMovement.Goal(request=request))
    goal = demo.spin_until(goal_future.done, 'the planner to accept the goal') and \
        goal_future.result()
    result_future = goal.get_result_async()
    demo.spin_until(result_future.done, 'the plan')
    plan = convert.outcome_from_msg(result_future.result().result.result)
    if not plan.ok:
        raise DemoError(f'planning failed ({convert.STATUS_NAMES.get(plan.status)}): '
                        f'{plan.message}')

    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    rollout_id = f'{request.request_id}-rollout'
    got = {}

    def on_executed(data):
        if convert.decode_joint_trajectory(data).frame_id == rollout_id:
            got.setdefault('executed', data)

    def on_status(msg):
        if msg.rollout_id == rollout_id:
            got.setdefault('status', msg)

    demo.node.create_subscription(JointTrajectory, 'executed_trajectory', on_executed,
                                  reliable, raw=True)
    demo.node.create_subscription(RolloutStatus, 'rollout_status', on_status,
                                  QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    profile_pub = demo.node.create_publisher(JointTrajectory, 'torque_profile', reliable)
    # Matched by every subscriber on the graph (the simulator, and the recorder if running).
    demo.spin_until(lambda: 0 < demo.node.count_subscribers('torque_profile')
                    <= profile_pub.get_subscription_count(), 'the simulator on torque_profile')
    for topic in ('executed_trajectory', 'rollout_status'):
        demo.spin_until(lambda t=topic: demo.node.count_publishers(t) > 0,
                        f'the simulator on {topic}')
    reset = demo.call(demo.reset_client, ResetArm.Request(
        position=plan.q[0].tolist(), velocity=[0.0, 0.0], effort=plan.z[0].tolist()),
        'the simulator reset')
    if not reset.success:
        raise DemoError(f'the simulator refused the reset: {reset.message}')
    profile_pub.publish(convert.encode_joint_trajectory(
        plan.t, plan.q, plan.qd, plan.qdd, plan.z, frame_id=rollout_id))
    demo.spin_until(lambda: 'status' in got and 'executed' in got, 'the rollout to end')
    status = got['status']
    if status.status != RolloutStatus.STATUS_DONE:
        raise DemoError(f'the rollout did not finish: {status.message}')
    executed = convert.decode_joint_trajectory(got['executed'])
    arm = Arm(gravity=m.gravity, payload_mass=m.payload_mass)
    hand = arm.forward_kinematics(executed.positions)
    count = min(hand.shape[0], plan.hand.shape[0])
    deviation = float(np.max(np.linalg.norm(hand[:count] - plan.hand[:count], axis=1)))
    final_error = float(np.linalg.norm(hand[-1] - np.asarray(m.goal)))
    plot = demo.out_dir / 'paths.png'
    _plot_paths(plot, {'t': plan.t, 'hand': plan.hand},
                {'t': executed.t, 'hand': hand},
                f'{m.name}: planned (min torque change) and executed')
    return {
        'scenario': 'plan_and_play', 'movement': m.name, 'description': m.description,
        'start': list(m.start), 'goal': list(m.goal), 'duration': m.duration,
        'cost_torque_change': plan.cost_torque_change, 'solve_time': plan.solve_time,
        'iterations': plan.iterations, 'samples': int(status.samples),
        'final_hand_error': final_error, 'max_path_deviation': deviation, 'plot': str(plot),
    }


#: Scenarios run in order; each takes the Demo and returns its summary dict.
SCENARIOS = {'plan_and_play': plan_and_play}
#: Topics every scenario relies on the recorder to have before it starts.
RECORDED_TOPICS = ('plan_result', 'joint_states', 'torque_profile', 'executed_trajectory',
                   'rollout_status')


def _summary_lines(summary):
    lines = []
    for item in summary['scenarios']:
        lines += [
            f"movement     {item['movement']}: {item['description']}",
            f"             ({item['start'][0]:.3f}, {item['start'][1]:.3f}) m -> "
            f"({item['goal'][0]:.3f}, {item['goal'][1]:.3f}) m in {item['duration']:g} s",
            f"C_T          {item['cost_torque_change']:.6g} N^2 m^2/s "
            f"(solved in {1e3 * item['solve_time']:.1f} ms, {item['iterations']} iterations)",
            f"final error  {1e3 * item['final_hand_error']:.4f} mm from the goal after "
            f"playing the plan on the simulator ({item['samples']} samples); path within "
            f"{1e3 * item['max_path_deviation']:.4f} mm of the plan",
            f"plot         {item['plot']}",
        ]
    lines.append(f"recording    {summary['recording'] or 'none (no recorder installed)'}")
    lines.append(f"run folder   {summary['out_dir']}")
    return lines


def build_parser():
    """Return the argument parser of ``mtc-demo``."""
    parser = argparse.ArgumentParser(prog='mtc-demo', description=__doc__.splitlines()[1])
    parser.add_argument('--out', default='runs', metavar='DIR',
                        help='folder for the run folders (default: runs)')
    parser.add_argument('--movement', default='fig3f', choices=sorted(MOVEMENTS),
                        help='movement of Uno et al. (1989) to plan (default: fig3f, T4 -> T6)')
    parser.add_argument('--timeout', type=float, default=60.0, metavar='S',
                        help='bound of every wait, s (default 60)')
    return parser


class _Terminated(Exception):
    """SIGTERM received."""


def _on_sigterm(signum, frame):
    raise _Terminated()


def main(argv=None):
    """Run the demo; return the exit status (see the module docstring)."""
    args = build_parser().parse_args(argv)
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        sys.stderr.write(f'mtc-demo: error: --timeout must be positive, got {args.timeout}\n')
        return 2
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    out_dir = Path(args.out).resolve() / f'demo-{stamp}'
    suffix = 1
    while out_dir.exists():
        out_dir = out_dir.with_name(f'demo-{stamp}_{suffix}')
        suffix += 1
    previous_term = signal.signal(signal.SIGTERM, _on_sigterm)
    demo = Demo(out_dir, args.timeout, MOVEMENTS[args.movement])
    status, summary = 1, {'out_dir': str(out_dir), 'scenarios': [], 'recording': None}
    print(f'mtc-demo: starting the nodes (logs in {demo.log_dir})', flush=True)
    try:
        demo.start_system()
        print(f'mtc-demo: started {", ".join(c.name for c in demo.children)}; waiting for '
              'them on the ROS graph', flush=True)
        demo.wait_ready(RECORDED_TOPICS)
        for name, scenario in SCENARIOS.items():
            print(f'mtc-demo: scenario {name}', flush=True)
            summary['scenarios'].append(scenario(demo))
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
