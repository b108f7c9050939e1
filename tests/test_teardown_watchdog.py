"""No process outlives its launch, even when rclpy hangs holding the GIL (cpf_core.ros.spin).

Both cases hang on purpose inside a C loop that keeps the GIL and checks no signal (the builtin
sum over a huge range), where no Python thread, timer or signal handler can run:
* teardown: faulthandler's C watchdog ends the process after the limit, with the traceback;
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

from cpf_core.ros import spin as spin_mod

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


def test_a_teardown_that_hangs_holding_the_gil_ends_within_the_limit():
    code = textwrap.dedent(f'''
        from cpf_core.ros.spin import teardown
        class Ex:
            def remove_node(self, n): pass
            def shutdown(self, timeout_sec=None): pass
        class Node:
            def destroy_node(self):
                {HANG}
        teardown(Ex(), [Node()], code=0, limit=2.0)
        print('teardown returned')
    ''')
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    wall = time.monotonic() - t0
    assert p.returncode == 1, (p.returncode, p.stderr[-2000:])        # faulthandler's exit
    assert 'teardown returned' not in p.stdout
    assert 'destroy_node' in p.stderr and 'Timeout' in p.stderr, p.stderr[-2000:]
    assert wall < 2.0 + 20.0                                          # not the minutes of the hang
    assert 'did not finish' not in p.stderr                           # the Python timer never ran


def test_a_node_that_hangs_after_its_launch_is_killed_is_gone_after_the_grace():
    child = textwrap.dedent(f'''
        import signal, sys
        from cpf_core.ros.spin import exit_with_parent
        signal.signal(signal.SIGTERM, lambda *a: sys.exit(0))      # a Python handler: never runs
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
