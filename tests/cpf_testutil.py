"""Helpers for the system tests: processes that are always stopped, deadline loops."""
import os
import signal
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class Procs:
    """Starts child processes in their own session and kills their whole group on teardown."""

    def __init__(self, logdir):
        self.logdir = logdir
        self.procs = []

    def start(self, args, name, env=None, **kw):
        log = open(os.path.join(self.logdir, f'{name}.log'), 'w')
        full_env = dict(os.environ)
        full_env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        if env:
            full_env.update(env)
        p = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, env=full_env,
                             start_new_session=True, cwd=ROOT, **kw)
        p.log_path = log.name
        p.log_file = log
        self.procs.append(p)
        return p

    def python(self, code, name, **kw):
        return self.start([sys.executable, '-c', code], name, **kw)

    def stop(self, p, sig=signal.SIGINT, timeout=5.0):
        if p.poll() is None:
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                pass
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                p.wait(5)
        p.log_file.close()

    def stop_all(self):
        for p in reversed(self.procs):
            self.stop(p)


def wait_until(pred, timeout, step=0.05):
    """Deadline loop: poll pred() until true or the deadline passes; returns the last value."""
    deadline = time.monotonic() + timeout
    val = pred()
    while not val and time.monotonic() < deadline:
        time.sleep(step)
        val = pred()
    return val
