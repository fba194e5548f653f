# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The process life of every node of this package: start, spin, stop cleanly, exit with a code.

Each node's ``main`` is one call to :func:`run_node`, so the four nodes stop the same way on
SIGINT and SIGTERM, report bad start-up parameters the same way, and never leave a traceback
for what is only a shutdown arriving in the middle of a ROS call.

A node run as its process's program (``main()`` without arguments: the console scripts and
``python -m``) ends its process as soon as ROS is shut down, through the C library's
``exit`` and without the interpreter's finalisation. The DDS participant is deleted first
(:func:`_release_dds`), and the C library's exit runs Fast DDS's own clean-up of its
shared-memory ports; what the interpreter's finalisation added was freeing the compiled
numba kernels and the imported modules, which took 1 to 4 s on this machine under load
(measured: a bare rclpy node 0.9 s, the planner with its kernels 2.3 to 5 s), longer than
the 2 s a node has to stop.
"""

import ctypes
import signal
import sys

import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.signals import SignalHandlerOptions

from mtc_planner.ros.dds_env import use_project_profile

__all__ = ['EXIT_OK', 'EXIT_BAD_PARAMETERS', 'run_node', 'autostart_lifecycle', 'stop_on_sigint']

#: Exit code of a clean stop (SIGINT, SIGTERM, or the context shut down).
EXIT_OK = 0
#: Exit code when the node cannot start: a parameter out of range, a bad combination of
#: values, or a lifecycle start-up transition that failed.
EXIT_BAD_PARAMETERS = 2
#: A node run as its process's program ends this long after SIGINT or SIGTERM, s, even if its
#: stop or the clean-up after it hangs (the budget is 2 s).
STOP_WATCHDOG_S = 1.7
#: Longest wait of a node's executor between two looks for a stop signal, s.
SIGNAL_POLL_S = 0.05


def stop_on_sigint():
    """
    Make SIGINT raise KeyboardInterrupt even where the process started with it ignored.

    A shell without job control starts background jobs with SIGINT ignored, and Python and
    rclpy keep it so; a tool of this package (``mtc-demo``, ``mtc-replay``, ``mtc-request``)
    must still stop on SIGINT (``kill -INT``, a launcher's stop). Call it before
    ``rclpy.init``. Nodes stop on SIGINT and SIGTERM without KeyboardInterrupt
    (:func:`run_node`).
    """
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def autostart_lifecycle(node):
    """
    Configure and activate a lifecycle node whose ``config.autostart`` asks for it.

    Parameters
    ----------
    node : rclpy.lifecycle.LifecycleNode
        A node with a ``config`` attribute holding ``autostart``.

    Returns
    -------
    bool
        False when a transition failed.

    """
    if not node.config.autostart:
        return True
    return (node.trigger_configure() == TransitionCallbackReturn.SUCCESS and
            node.trigger_activate() == TransitionCallbackReturn.SUCCESS)


def run_node(name, make_node, argv=None, *, executor=None, start=None, stop=None):
    """
    Run a node until SIGINT or SIGTERM and return the process's exit code.

    Parameters
    ----------
    name : str
        Executable name, for messages.
    make_node : callable
        ``make_node() -> Node``, called once rclpy is initialised.
    argv : list of str, optional
        Command line (ROS arguments included); default ``sys.argv``.
    executor : callable, optional
        ``executor() -> Executor``; a ``SingleThreadedExecutor`` by default.
    start : callable, optional
        ``start(node) -> bool`` run before spinning (e.g. :func:`autostart_lifecycle`);
        False ends the process with :data:`EXIT_BAD_PARAMETERS`.
    stop : callable, optional
        ``stop(node)`` run before the executor shuts down: join worker threads, finish files.

    Returns
    -------
    int
        :data:`EXIT_OK` or :data:`EXIT_BAD_PARAMETERS`. With `argv` None (the process's own
        program) the process exits with that code instead of returning.

    """
    code = _run(name, make_node, argv, executor, start, stop, program=argv is None)
    if argv is None:
        # The process's own program: end it now (see the module docstring).
        _release_dds()
        sys.stdout.flush()
        sys.stderr.flush()
        _exit_process(code)
    return code


def _release_dds():
    """
    Delete the DDS participant and rclpy's signal thread before the process exits.

    Fast DDS deletes a context's participant with its last node, but a destroyed node's
    handles can sit in reference cycles (a node and its callbacks) until the garbage
    collector runs, and without the interpreter's finalisation it never would: the C
    library's ``exit`` then deleted the participant from a static destructor while rmw's
    discovery thread was still taking samples from it (seen here: "pure virtual method
    called", a heap-corruption abort, a hang past the 2 s a node has to stop; about one stop
    in 50 of the simulator run as fast as possible under load). Collecting the cycles deletes
    the participant in order, with its threads joined; rclpy's signal thread is joined as
    ``rclpy.shutdown`` would.
    """
    import gc

    from rclpy.signals import uninstall_signal_handlers

    gc.collect()
    uninstall_signal_handlers()


def _exit_process(code):
    """
    End the process with `code`, skipping Python's finalisation but not the C library's.

    The C library's ``exit`` runs the static destructors and ``atexit`` handlers of the
    loaded native libraries: Fast DDS's shared-memory ports and their mutexes are removed
    there (``os._exit`` would leave them in /dev/shm).
    """
    ctypes.CDLL(None).exit(int(code))


class _SigEvent(ctypes.Structure):
    """glibc's ``struct sigevent`` (64 bytes on Linux), for a SIGEV_THREAD timer."""

    _fields_ = [('sigev_value', ctypes.c_void_p),
                ('sigev_signo', ctypes.c_int),
                ('sigev_notify', ctypes.c_int),
                ('sigev_notify_function', ctypes.c_void_p),
                ('sigev_notify_attributes', ctypes.c_void_p),
                ('_pad', ctypes.c_byte * 32)]


class _TimeSpec(ctypes.Structure):
    _fields_ = [('tv_sec', ctypes.c_long), ('tv_nsec', ctypes.c_long)]


class _ITimerSpec(ctypes.Structure):
    _fields_ = [('it_interval', _TimeSpec), ('it_value', _TimeSpec)]


_SIGEV_THREAD = 2
_CLOCK_MONOTONIC = 1


def _arm_stop_watchdog(seconds=STOP_WATCHDOG_S):
    """
    End the process with exit code 0 `seconds` from now, whatever the stop is doing.

    A node must exit within 2 s of SIGINT or SIGTERM; its stop takes 0.1 to 0.6 s here. The
    watchdog bounds a hang in the node's stop, the ROS and DDS clean-up or the exit. It is a
    POSIX timer whose expiry runs the C library's ``_exit(0)`` on a thread of the C
    library's own, so it fires even while the main thread holds the GIL inside a ROS call (a
    Python timer thread, the first watchdog, could not: a simulator stopped in a fresh-clone
    run still ran 2 s after SIGTERM). Fast DDS's shared-memory files may then be left, which
    ``python -m mtc_planner.ros.dds_env`` removes. Returns False where no such timer can be
    made (the stop is then unguarded).
    """
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        event = _SigEvent(sigev_value=None, sigev_notify=_SIGEV_THREAD,
                          sigev_notify_function=ctypes.cast(libc._exit, ctypes.c_void_p).value)
        timer = ctypes.c_void_p()
        if libc.timer_create(_CLOCK_MONOTONIC, ctypes.byref(event), ctypes.byref(timer)):
            return False
        whole = int(seconds)
        spec = _ITimerSpec(it_value=_TimeSpec(whole, int((seconds - whole) * 1e9)))
        return libc.timer_settime(timer, 0, ctypes.byref(spec), None) == 0
    except (AttributeError, OSError):
        return False


class _StopRequest:
    """
    SIGINT's and SIGTERM's handler in a node: note the signal, arm the watchdog.

    Python runs it in the main thread between two bytecodes; the executor polls for it (at
    most :data:`SIGNAL_POLL_S` apart) and stops between callbacks.
    """

    def __init__(self, program):
        self.signum = None
        self._program = program

    def __call__(self, signum, frame):
        if self.signum is None and self._program:
            _arm_stop_watchdog()
        self.signum = signum


def _run(name, make_node, argv, executor, start, stop, program=False):
    # The node stops on SIGINT and SIGTERM between callbacks, by a flag its executor loop
    # polls. Not through rclpy's signal handling: its handler shuts the context down from a
    # thread of its own, and SIGTERM stops that way outlived the 2 s budget in three
    # fresh-clone runs (so did SIGINT once it went that way too). Nor by KeyboardInterrupt:
    # Python raises it wherever the main thread is, also in the middle of a callback or of
    # the stop that finishes the recorder's file (most likely what cut a chunk short in a
    # recording of one fresh-clone run). The handlers also cover a process started with
    # SIGINT ignored (a background job).
    stop_request = _StopRequest(program)
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, stop_request)
    use_project_profile()
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    spinner = executor() if executor is not None else SingleThreadedExecutor()
    try:
        node = make_node()
        spinner.add_node(node)
        if stop_request.signum is None and start is not None and not start(node):
            print(f'{name}: start-up transition failed', file=sys.stderr)
            return EXIT_BAD_PARAMETERS
        while stop_request.signum is None:
            spinner.spin_once(timeout_sec=SIGNAL_POLL_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, InvalidParameterValueException) as error:
        print(f'{name}: {error}', file=sys.stderr)
        return EXIT_BAD_PARAMETERS
    except Exception:  # noqa: B902 - only a shutdown during a ROS call is a clean stop
        # Another thread can shut the context down while a ROS call runs; rclpy then raises
        # RCLError rather than ExternalShutdownException.
        if rclpy.ok():
            raise
    finally:
        if program and stop_request.signum is None:
            # Stopping for another reason (the context shut down, an error): the watchdog
            # bounds the rest as well.
            _arm_stop_watchdog()
        if node is not None and stop is not None:
            stop(node)
        spinner.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return EXIT_OK
