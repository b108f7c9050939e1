"""Helpers for the tests: processes that are always stopped, deadline loops, the installed tools.

Importable from every test folder: pytest.ini puts this folder on the import path (`pythonpath`)."""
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


def alive(pid):
    """pid is a process that has not ended (a zombie has)."""
    try:
        with open(f'/proc/{pid}/stat', 'rb') as f:
            return f.read().rsplit(b')', 1)[1].split()[0] != b'Z'
    except OSError:
        return False


def wait_until(pred, timeout, step=0.05):
    """Deadline loop: poll pred() until true or the deadline passes; returns the last value."""
    deadline = time.monotonic() + timeout
    val = pred()
    while not val and time.monotonic() < deadline:
        time.sleep(step)
        val = pred()
    return val


def tool(name, package='cpf_tools'):
    """Path of an installed console script, <prefix>/lib/<package>/<name> on AMENT_PREFIX_PATH, as
    `ros2 run <package> <name>` finds it. A missing one fails the test (the workspace is not built
    or the environment is not entered), it is not skipped."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for prefix in prefixes:
        path = os.path.join(prefix, 'lib', package, name)
        if os.access(path, os.X_OK):
            return path
    raise FileNotFoundError(f'no executable lib/{package}/{name} under AMENT_PREFIX_PATH={prefixes} '
                            '(run scripts/setup.sh and source scripts/env.sh)')


# keys of a loaded bag (cpf_tools.bagmetrics.load_bag) that hold wall-clock quantities: two
# lockstep runs differ in them and only in them
WALL_CLOCK_FIELDS = ('recv_ns', 'topics', 'compute_time')
