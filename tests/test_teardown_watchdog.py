"""No process outlives its launch, even when rclpy hangs holding the GIL (cpf_core.ros.spin).

Both cases hang on purpose inside a C loop that keeps the GIL and checks no signal (the builtin
sum over a huge range), where no Python thread, timer or signal handler can run:
* teardown: faulthandler's C watchdog dumps the traceback after the limit, and a native timer
  (exit_later) ends the process with the node's exit code;
* a node whose launch.sh is SIGKILLed: PR_SET_PDEATHSIG's SIGTERM cannot be handled, and the
  guardian of exit_with_parent SIGKILLs it PARENT_GRACE s after the parent died.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from cpf_core.ros import spin as spin_mod

pytestmark = pytest.mark.system

HANG = 'sum(range(10 ** 12))'   # minutes of C with the GIL held and no signal check


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:                                    # a zombie of ours is gone for this purpose
        with open(f'/proc/{pid}/stat') as f:
            return f.read().split(')')[-1].split()[0] != 'Z'
    except FileNotFoundError:
        return False


def _teardown_script(hang: bool, code: int, limit: float, after: str = '') -> str:
    return textwrap.dedent(f'''
        import time
        from cpf_core.ros.spin import teardown
        class Ex:
            def remove_node(self, n): pass
            def shutdown(self, timeout_sec=None): pass
        class Node:
            def destroy_node(self):
                {HANG if hang else 'pass'}
        teardown(Ex(), [Node()], code={code}, limit={limit})
        print('teardown returned', flush=True)
        {after}
    ''')


def test_a_teardown_that_hangs_holding_the_gil_ends_within_the_limit_with_the_nodes_code():
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, '-c', _teardown_script(True, 3, 2.0)], capture_output=True, text=True,
                       timeout=60)
    wall = time.monotonic() - t0
    assert p.returncode == 3, (p.returncode, p.stderr[-2000:])        # the node's code, not 1
    assert 'teardown returned' not in p.stdout
    assert 'destroy_node' in p.stderr and 'Timeout' in p.stderr, p.stderr[-2000:]   # the traceback first
    assert wall < 2.0 + spin_mod.NATIVE_EXIT_AFTER + 20.0               # not the minutes of the hang
    assert 'did not finish' not in p.stderr                           # the Python timer never ran


def test_a_teardown_that_finishes_disarms_its_watchdogs():
    # the process lives on after teardown (tests tear down in-process): no late exit, no traceback
    p = subprocess.run([sys.executable, '-c', _teardown_script(False, 3, 0.5, "time.sleep(2.0); print('alive')")],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, (p.returncode, p.stderr[-2000:])
    assert p.stdout.split() == ['teardown', 'returned', 'alive'] and 'Timeout' not in p.stderr


def test_exit_later_ends_the_process_with_its_code_and_can_be_disarmed():
    code = textwrap.dedent('''
        import time
        from cpf_core.ros.spin import exit_later
        exit_later(0.3, 0)()                  # disarmed at once: never fires
        assert exit_later(0.5, 42) is not None
        print('armed', flush=True)
        time.sleep(30)
        print('slept')
    ''')
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 42 and p.stdout.split() == ['armed'], (p.returncode, p.stdout, p.stderr[-2000:])
    assert time.monotonic() - t0 < 20.0


def test_a_node_that_hangs_after_its_launch_is_killed_is_gone_after_the_grace():
    child = textwrap.dedent(f'''
        import signal
        from cpf_core.ros.spin import exit_with_parent
        # SIGTERM is ignored, whether its Python handler runs before the hang begins (a busy machine
        # can pause the child between 'armed' and the sum) or never (inside it)
        signal.signal(signal.SIGTERM, lambda *a: None)
        assert exit_with_parent()
        print('armed', flush=True)
        {HANG}
    ''')
    parent = textwrap.dedent('''
        import os, subprocess, sys, time
        env = dict(os.environ, CPF_PARENT_PID=str(os.getpid()))
        c = subprocess.Popen([sys.executable, '-c', sys.argv[1]], env=env, stdout=subprocess.PIPE,
                             text=True, start_new_session=True)
        assert c.stdout.readline().strip() == 'armed'
        print(c.pid, flush=True)
        time.sleep(600)
    ''')
    p = subprocess.Popen([sys.executable, '-c', parent, child], stdout=subprocess.PIPE, text=True)
    pid = None
    try:
        pid = int(p.stdout.readline())
        assert _alive(pid)
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=10)
        t0 = time.monotonic()
        limit = spin_mod.PARENT_GRACE + 15.0
        while _alive(pid) and time.monotonic() - t0 < limit:
            time.sleep(0.1)
        gone_after = time.monotonic() - t0
        assert not _alive(pid), f'the hung node {pid} outlived its parent by {limit:g} s'
        assert gone_after >= spin_mod.PARENT_GRACE - 1.0      # the grace was given first
    finally:
        if p.poll() is None:
            p.kill()
        if pid is not None and _alive(pid):
            os.kill(pid, signal.SIGKILL)


def _python(code: str, unbuffered: bool = True) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter, DDS on this machine; ``unbuffered`` False: without
    PYTHONUNBUFFERED, so that its stdout into the pipe is block-buffered."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    if not unbuffered:
        env.pop('PYTHONUNBUFFERED', None)
    return subprocess.run([sys.executable, '-c', textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=120, env=env)


def test_a_node_that_is_done_ends_with_its_code_its_output_flushed_and_no_finalisation():
    # run_node ends the process after its teardown (end_process): the node's exit code, what it
    # printed without a flush, and no interpreter finalisation (an atexit handler does not run:
    # Fast DDS's destructors there have segfaulted after complete runs, ros2/rmw_fastrtps#761)
    p = _python('''
        import atexit, sys
        from rclpy.node import Node
        from cpf_core.ros.spin import run_node
        class Done(Node):
            def __init__(self):
                super().__init__('cpf_end_process_test')
                self.done, self.exit_code = True, 3
                print('built')                       # no flush: end_process flushes it
                sys.stderr.write('err line\\n')
        atexit.register(lambda: print('finalised', flush=True))
        run_node(Done, 'test')
        print('returned', flush=True)
    ''', unbuffered=False)                                # stdout block-buffered: the flush is tested
    assert p.returncode == 3, (p.returncode, p.stdout, p.stderr[-2000:])
    assert p.stdout.split() == ['built'], (p.stdout, p.stderr[-2000:])
    assert 'err line' in p.stderr and 'Timeout' not in p.stderr and 'destroying' not in p.stderr, p.stderr[-2000:]


def test_a_factory_error_returns_its_code_to_an_in_process_caller():
    p = _python('''
        from cpf_core.ros.spin import run_node
        def bad():
            raise ValueError('no such thing')
        print('code', run_node(bad, 'test', {ValueError: 'invalid settings'}), flush=True)
    ''')
    assert p.returncode == 0 and p.stdout.split() == ['code', '2'], (p.returncode, p.stdout, p.stderr[-2000:])
    assert '[cpf test] invalid settings: no such thing' in p.stderr


def test_a_second_sigint_during_the_teardown_does_not_break_it_off():
    # launch.sh sends SIGINT, then again to a node that still runs: the teardown ignores it and the
    # process still ends through end_process (its code, no finalisation)
    p = _python('''
        import atexit, os, signal, time
        from rclpy.node import Node
        from cpf_core.ros import spin
        class Done(Node):
            def __init__(self):
                super().__init__('cpf_second_sigint_test')
                self.done, self.exit_code = True, 4
            def destroy_node(self):
                os.kill(os.getpid(), signal.SIGINT)    # the second SIGINT, inside the teardown
                time.sleep(0.2)                        # (a handler would run here)
                print('destroyed', flush=True)
                super().destroy_node()
        atexit.register(lambda: print('finalised', flush=True))
        spin.run_node(Done, 'test')
    ''')
    assert p.returncode == 4, (p.returncode, p.stdout, p.stderr[-2000:])
    assert p.stdout.split() == ['destroyed'] and 'KeyboardInterrupt' not in p.stderr, (p.stdout, p.stderr[-2000:])
