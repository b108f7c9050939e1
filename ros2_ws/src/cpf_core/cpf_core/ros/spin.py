"""The executor and spin loop every process of the system uses (a ROS-side module: imports rclpy).

The EventsExecutor makes a lockstep step much cheaper than rclpy's wait-set
SingleThreadedExecutor (docs/architecture.md, "Executors"; bench/profile_notes.md, "Executor").
With the rclpy 7.1.x wheels its spin() runs no callback at all (subscriptions, timers and
services alike); spin_once(timeout) runs them all, including subscriptions created and destroyed
at runtime and steady-clock timers. So every node loops on spin_once here.
"""
from __future__ import annotations

from typing import Callable

import ctypes
import sys
import traceback

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.utilities import get_default_context

from ..throttle import Throttle


def make_executor(kind: str = 'events') -> Executor:
    """'events' (the default everywhere) or 'single' (the SingleThreadedExecutor, for comparison)."""
    if kind == 'single':
        return SingleThreadedExecutor()
    from rclpy.experimental import EventsExecutor
    return EventsExecutor()


def spin(executor: Executor, context=None, until: Callable[[], bool] = lambda: False,
         timeout: float = 0.5) -> None:
    """spin_once(timeout) until rclpy shuts down or until() is true. KeyboardInterrupt and
    ExternalShutdownException reach the caller, whose main() handles them.

    The last line of defence of "no input stops a node": an exception that escapes a callback
    (a bug that some input reaches) is printed with its traceback on stderr, at most once per
    LOG_THROTTLE s per place, counted in ``callback_errors``, and the node goes on."""
    throttle = Throttle(ERROR_THROTTLE)
    while rclpy.ok(context=context) and not until():
        try:
            executor.spin_once(timeout_sec=timeout)
        except (KeyboardInterrupt, ExternalShutdownException):
            raise
        except Exception as e:                      # noqa: BLE001 - see the docstring
            global callback_errors
            callback_errors += 1
            tb = traceback.extract_tb(e.__traceback__)
            where = f'{tb[-1].filename}:{tb[-1].lineno}' if tb else '?'
            line = throttle((type(e).__name__, where),
                            f'[cpf] error in a callback, ignored ({callback_errors} so far): '
                            f'{type(e).__name__}: {e}\n{"".join(traceback.format_tb(e.__traceback__))}')
            if line:
                print(line, file=sys.stderr, flush=True)


ERROR_THROTTLE = 2.0        # [s wall]
callback_errors = 0         # exceptions spin() caught in this process


PARENT_PID_ENV = 'CPF_PARENT_PID'


PARENT_GRACE = 5.0          # [s wall] after launch.sh dies, before the guardian SIGKILLs a node


def exit_with_parent() -> bool:
    """Exit when the process named by $CPF_PARENT_PID dies.

    launch.sh sets CPF_PARENT_PID to its own pid before it starts the nodes, each in a session of
    its own, so that no node outlives it, even when it is killed with SIGKILL:
      * prctl(PR_SET_PDEATHSIG, SIGTERM) (Linux; elsewhere a daemon thread polls the parent pid):
        rclpy's SIGTERM handler then shuts the node down as Ctrl-C would;
      * a guardian process (``sh``, no Python) waits for the parent to die and, if this process
        is still alive PARENT_GRACE s later, sends it SIGKILL. A Python signal handler or
        watchdog thread needs the GIL, and a node hung inside rclpy's C teardown holding it has
        been seen to ignore SIGTERM for half an hour; the guardian does not depend on either.
    Without the variable it does nothing (a node started by hand or by `ros2 run` lives as
    before). Returns whether it is armed."""
    import os
    import signal
    value = os.environ.get(PARENT_PID_ENV, '')
    try:
        parent = int(value)
    except ValueError:
        return False
    if parent <= 1:
        return False
    armed = False
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        armed = libc.prctl(1, int(signal.SIGTERM), 0, 0, 0) == 0      # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        armed = False
    if os.getppid() != parent:
        # the parent died before the death signal was armed (or this process is not its child)
        os.kill(os.getpid(), signal.SIGTERM)
        return True
    start_guardian(parent, os.getpid(), PARENT_GRACE)
    if not armed:
        import threading
        import time

        def watch():
            while os.getppid() == parent:
                time.sleep(0.5)
            os.kill(os.getpid(), signal.SIGTERM)
        threading.Thread(target=watch, name='exit_with_parent', daemon=True).start()
    return True


GUARDIAN_SH = (
    'p=$1; c=$2; g=$3; '
    'while kill -0 "$p" 2>/dev/null && kill -0 "$c" 2>/dev/null; do sleep 0.5; done; '
    'kill -0 "$c" 2>/dev/null || exit 0; '
    'i=0; while kill -0 "$c" 2>/dev/null && [ "$i" -lt "$((g * 10))" ]; do sleep 0.1; i=$((i + 1)); done; '
    'kill -KILL "$c" 2>/dev/null; exit 0')


def start_guardian(parent: int, child: int, grace: float) -> int:
    """Start the guardian of ``child``: a detached ``sh`` that exits with the child, and SIGKILLs
    it ``grace`` s [wall, rounded up to whole seconds] after ``parent`` dies. Returns its pid."""
    import math
    import subprocess
    proc = subprocess.Popen(['sh', '-c', GUARDIAN_SH, 'cpf-guardian', str(int(parent)), str(int(child)),
                             str(max(1, math.ceil(grace)))],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True, close_fds=True)
    return proc.pid


def run_node(factory: Callable[[], object], name: str, errors: dict | None = None, args=None,
             executor: str = 'events', linger: float = 0.0) -> int:
    """The body of every node's main(): the Jazzy pattern (rclpy.init, build, spin, destroy,
    try_shutdown) once, for every entry point.

    factory() builds the node, or a list of nodes on one executor. ``errors`` maps exception
    types the factory may raise (an invalid scenario, a bad parameter) to the words that
    introduce the reason on stderr; any of them gives exit code 2. A node with a ``done``
    attribute is spun until it is true (every node's, for several), then for ``linger`` s more (so that its last reliable
    messages are delivered) and, for a node with a ``delivered()`` method, until it says its last
    messages were acknowledged by every reader (a slow link), for DELIVER_LIMIT s at most; its
    ``exit_code`` (default 0) is the process's exit code. The process exits with launch.sh
    (exit_with_parent).

    After a complete teardown the process ends at once (end_process), without the interpreter's
    finalisation: Fast DDS has been seen to segfault in its destructors there after a complete run
    (exit 139, no Python frame; ros2/rmw_fastrtps#761, whose workaround is quick_exit). Only a
    factory error returns (code 2), so that an in-process caller, a test, gets it."""
    from rclpy.exceptions import InvalidParameterTypeException, ParameterException
    exit_with_parent()
    known = dict(errors or {})
    known.setdefault((ParameterException, InvalidParameterTypeException), 'invalid parameter')
    rclpy.init(args=args)
    try:
        made = factory()
    except tuple(t for types in known for t in (types if isinstance(types, tuple) else (types,))) as e:
        label = next(v for k, v in known.items() if isinstance(e, k))
        print(f'[cpf {name}] {label}: {e}', file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        return 2
    nodes = list(made) if isinstance(made, (list, tuple)) else [made]
    ex = make_executor(executor)
    for n in nodes:
        ex.add_node(n)
    code = 0
    done = lambda: all(getattr(n, 'done', False) for n in nodes)  # noqa: E731
    try:
        spin(ex, nodes[0].context, until=done, timeout=0.1)
        if done():
            code = max(int(getattr(n, 'exit_code', 0)) for n in nodes)
            import time
            t_end = time.monotonic() + linger
            acked = lambda: all(n.delivered() for n in nodes if hasattr(n, 'delivered'))  # noqa: E731
            spin(ex, nodes[0].context, until=lambda: time.monotonic() >= t_end and (
                acked() or time.monotonic() >= t_end + DELIVER_LIMIT), timeout=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        ignore_stop_signals()        # launch.sh's second SIGINT must not break off the teardown
        teardown(ex, nodes, code)
    end_process(code, nodes[0].context)


def ignore_stop_signals() -> None:
    """SIGINT and SIGTERM ignored from here on (the main thread only: elsewhere, nothing). launch.sh
    stops a node with SIGINT, and again if it still runs: rclpy's handlers stay installed after
    its shutdown, and a second SIGINT raised KeyboardInterrupt inside the teardown, which then
    went on into the interpreter's finalisation. The teardown has its own time limit."""
    import signal
    import threading
    if threading.current_thread() is not threading.main_thread():
        return
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def end_process(code: int, context=None, limit: float | None = None):
    """End the process with ``code`` now, skipping the interpreter's finalisation: drop the rclpy
    context (Context.destroy: rcl_context_fini once nothing holds it; the nodes' DDS entities went
    with teardown), flush Python's stdout and stderr and C's stdio, then os._exit. It runs under
    exit_later's native timer (``limit``, TEARDOWN_LIMIT s; where that is unavailable,
    faulthandler's exit, code 1), for a destructor that hangs."""
    import faulthandler
    import os
    limit = TEARDOWN_LIMIT if limit is None else float(limit)
    if exit_later(limit, code) is None:
        faulthandler.dump_traceback_later(limit, exit=True)
    try:
        (context or get_default_context()).destroy()
    except BaseException as e:                      # noqa: BLE001 - the process ends anyway
        print(f'[cpf] destroying the rclpy context: {type(e).__name__}: {e}', file=sys.stderr, flush=True)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except BaseException:                       # noqa: BLE001 - a closed pipe
            pass
    try:
        ctypes.CDLL(None).fflush(None)              # C's stdio (rcutils' console output, if on stdout)
    except BaseException:                           # noqa: BLE001
        pass
    os._exit(int(code) & 0xFF)


TEARDOWN_LIMIT = 5.0        # [s wall]
DELIVER_LIMIT = 10.0        # [s wall] after linger, at most, for a node's last messages to be acknowledged
NATIVE_EXIT_AFTER = 0.5     # [s wall] after the traceback: the native exit (exit_later)


class _Sigevent(ctypes.Structure):
    """glibc's struct sigevent (64 bytes) for SIGEV_THREAD: value, signo, notify, function, attributes."""
    _fields_ = [('value', ctypes.c_void_p), ('signo', ctypes.c_int), ('notify', ctypes.c_int),
                ('function', ctypes.c_void_p), ('attributes', ctypes.c_void_p),
                ('pad', ctypes.c_int * 8)]


class _Timespec(ctypes.Structure):
    _fields_ = [('sec', ctypes.c_long), ('nsec', ctypes.c_long)]


class _Itimerspec(ctypes.Structure):
    _fields_ = [('interval', _Timespec), ('value', _Timespec)]


def exit_later(delay: float, code: int):
    """Arm a POSIX timer (CLOCK_MONOTONIC, SIGEV_THREAD) whose expiry calls libc's _exit(code)
    on a thread of glibc's: C from end to end, so it ends the process with ``code`` even while
    another thread holds the GIL for ever. Returns a function that disarms it, or None where
    the timer is not available (then the caller keeps faulthandler's exit, code 1)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        create, settime, delete, exit_fn = libc.timer_create, libc.timer_settime, libc.timer_delete, libc['_exit']
    except (OSError, AttributeError):
        return None
    ev = _Sigevent(value=int(code) & 0xFF, notify=2,              # SIGEV_THREAD: function(value)
                   function=ctypes.cast(exit_fn, ctypes.c_void_p).value)
    timer = ctypes.c_void_p()
    if create(1, ctypes.byref(ev), ctypes.byref(timer)) != 0:     # CLOCK_MONOTONIC
        return None
    sec = max(float(delay), 1e-3)
    spec = _Itimerspec(value=_Timespec(int(sec), int((sec - int(sec)) * 1e9)))
    if settime(timer, 0, ctypes.byref(spec), None) != 0:
        delete(timer)
        return None
    return lambda: delete(timer)


def teardown(ex: Executor, nodes, code: int = 0, limit: float | None = None) -> None:
    """Remove the nodes from the executor, destroy them and shut rclpy down. rclpy's teardown
    has been seen to hang (EventHandler.__exit__, Node.destroy_node, Service.destroy) holding
    the GIL, where no Python thread or signal handler runs. The node's work is done by then, so
    the process still ends with ``code``: if teardown takes longer than ``limit``
    (TEARDOWN_LIMIT) s, faulthandler (a C thread that needs no GIL) dumps the stuck thread's
    traceback to stderr, and NATIVE_EXIT_AFTER s later a native timer (exit_later) ends the
    process with ``code``; where that timer is unavailable, faulthandler ends it, with exit
    code 1. A Python timer is tried first, a second before the limit, for a teardown that only
    waits with the GIL released."""
    import faulthandler
    import os
    import threading

    limit = TEARDOWN_LIMIT if limit is None else float(limit)

    def watchdog():
        print(f'[cpf] teardown did not finish within {limit:g} s; exiting', file=sys.stderr, flush=True)
        os._exit(code)
    timer = threading.Timer(max(limit - 1.0, 0.5 * limit), watchdog)
    timer.daemon = True
    timer.start()
    disarm = exit_later(limit + NATIVE_EXIT_AFTER, code)
    faulthandler.dump_traceback_later(limit, exit=disarm is None)
    try:
        for n in nodes:
            try:
                ex.remove_node(n)
            except Exception:                       # noqa: BLE001 - teardown goes on
                pass
        try:
            ex.shutdown(timeout_sec=1.0)
        except Exception:                           # noqa: BLE001
            pass
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown()
    finally:
        timer.cancel()
        faulthandler.cancel_dump_traceback_later()
        if disarm is not None:
            disarm()
