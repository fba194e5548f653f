# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
A subscription read by a thread of its own, outside the node's executor.

An rclpy executor rebuilds its wait set from every entity of its nodes on each spin (the
planner had 29: 3 subscriptions, a timer, the parameter and ``compute_plan`` services, the
action server and the endpoints' QoS event handlers), in Python, and then hands a message to
a callback; for the planner's requests that cost about 0.9 ms between the message's arrival
and the callback, and a further 0.6 ms to pass the request to the worker thread (``make
bench``, latency section, before this module). :class:`ThreadSubscription` keeps one
subscription out of the executor's wait set and lets the thread that serves it wait on that
subscription alone, in a wait set of two entities built once, so that a message reaches the
thread that acts on it with one wake-up.

It uses what ``rclpy.wait_for_message`` uses (``_rclpy.WaitSet``, ``take_message``), plus a
callback group that no executor may run, so the subscription is on the graph (with its QoS,
remaps and namespace) but never in an executor's wait set. A guard condition of its own lets
another thread wake the waiting one (the planner's stop).
"""

from __future__ import annotations

import threading

from rclpy.callback_groups import CallbackGroup
from rclpy.exceptions import InvalidHandle
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.utilities import timeout_sec_to_nsec

__all__ = ['ThreadSubscription']


class _NotForExecutors(CallbackGroup):
    """A callback group whose entities no executor waits on or runs."""

    def can_execute(self, entity):
        return False

    def beginning_execution(self, entity):
        return False

    def ending_execution(self, entity):
        pass


class ThreadSubscription:
    """
    A subscription whose messages one thread takes with :meth:`wait`, bypassing executors.

    Parameters
    ----------
    node : rclpy.node.Node
        The node the subscription belongs to (name, namespace, remaps, QoS overrides).
    msg_type : type
        The message class.
    topic : str
        The topic name, relative to the node's namespace as for ``create_subscription``.
    qos : rclpy.qos.QoSProfile
        The subscription's QoS.
    raw : bool
        Take serialised CDR bytes instead of message objects.

    Notes
    -----
    Only one thread may call :meth:`wait` at a time; :meth:`wake` may be called from any
    thread. Call :meth:`destroy` once that thread no longer waits, before the node is
    destroyed.

    """

    def __init__(self, node, msg_type, topic, qos, raw=False):
        self._node = node
        self._msg_type = msg_type
        self._raw = raw
        group = _NotForExecutors()
        self._sub = node.create_subscription(msg_type, topic, _never_called, qos,
                                             callback_group=group, raw=raw)
        self._guard = GuardCondition(None, group, context=node.context)
        self._lock = threading.Lock()
        self._wait_set = None
        self._destroyed = False

    @property
    def subscription(self):
        """Return the rclpy Subscription (for its topic name and publisher count)."""
        return self._sub

    def wake(self):
        """Make a :meth:`wait` in progress (or the next one) return at once."""
        with self._lock:
            if not self._destroyed:
                self._guard.trigger()

    def wait(self, timeout):
        """
        Wait for messages and return all that have arrived.

        Parameters
        ----------
        timeout : float or None
            Longest wait, s; 0 polls; None waits until a message arrives or :meth:`wake`.

        Returns
        -------
        list
            The messages taken (message objects, or bytes when ``raw``), oldest first; empty
            after a timeout, a wake-up, or once the subscription or its context is gone.

        """
        if self._destroyed or not self._node.context.ok():
            return []
        timeout_ns = -1 if timeout is None else timeout_sec_to_nsec(max(0.0, timeout))
        try:
            with self._sub.handle, self._guard.handle, self._node.context.handle:
                if self._wait_set is None:
                    self._wait_set = _rclpy.WaitSet(1, 1, 0, 0, 0, 0,
                                                    self._node.context.handle)
                wait_set = self._wait_set
                wait_set.clear_entities()
                wait_set.add_subscription(self._sub.handle)
                wait_set.add_guard_condition(self._guard.handle)
                wait_set.wait(timeout_ns)
                if self._sub.handle.pointer not in wait_set.get_ready_entities('subscription'):
                    return []
                return self._take_all()
        except (InvalidHandle, _rclpy.RCLError):
            # The node or the context went away while waiting: nothing more will arrive.
            return []

    def take(self):
        """Return the messages that have arrived, without waiting."""
        try:
            with self._sub.handle:
                return self._take_all()
        except (InvalidHandle, _rclpy.RCLError):
            return []

    def _take_all(self):
        out = []
        while True:
            taken = self._sub.handle.take_message(self._msg_type, self._raw)
            if taken is None:
                return out
            out.append(taken[0])

    def destroy(self):
        """Destroy the subscription and the guard condition (after the waiting thread ends)."""
        with self._lock:
            if self._destroyed:
                return
            self._destroyed = True
        self._wait_set = None
        self._node.destroy_subscription(self._sub)
        self._guard.destroy()


def _never_called(_msg):  # pragma: no cover - its callback group runs no callback
    raise AssertionError('a ThreadSubscription message reached an executor')
