"""scripts/launch.sh as a user runs it, for the system tests: started with a marker in its
environment so that every process of the run can be found by pid, and always cleaned up."""
import os
import signal
import subprocess
import uuid

from cpf_testutil import ROOT, wait_until

INSTALL = os.path.join(ROOT, 'ros2_ws', 'install')


def procs_with(marker):
    """[(pid, cmdline)] of the processes (other than this one) whose environment holds
    CPF_TEST_MARKER=marker."""
    found = []
    for d in os.listdir('/proc'):
        if not d.isdigit() or int(d) == os.getpid():
            continue
        try:
            with open(f'/proc/{d}/environ', 'rb') as f:
                env = f.read()
            with open(f'/proc/{d}/cmdline', 'rb') as f:
                cmd = f.read().replace(b'\0', b' ').decode(errors='replace')
            with open(f'/proc/{d}/stat', 'rb') as f:
                zombie = f.read().rsplit(b')', 1)[1].split()[0] == b'Z'
        except (OSError, IndexError):
            continue
        if not zombie and f'CPF_TEST_MARKER={marker}'.encode() in env.split(b'\0'):
            found.append((int(d), cmd))
    return found


def kill_marked(marker):
    """SIGKILL every process left with CPF_TEST_MARKER=marker (what a failed test left)."""
    for pid, _ in procs_with(marker):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def _hup_default():
    """In the child before exec: SIGHUP as a terminal session has it. A suite started under nohup
    (or a runner that ignores SIGHUP) passes the ignored SIGHUP on to launch.sh, and a shell cannot
    trap a signal ignored when it started: the SIGHUP case of test_signals then waited 60 s."""
    signal.signal(signal.SIGHUP, signal.SIG_DFL)


class Launch:
    """One scripts/launch.sh run with its own marker, log dir and output file.

    ``shell`` starts it the way a script does (`bash -c 'launch.sh ... & wait'`), so that the
    background job has SIGINT ignored, as bash does for non-interactive `&` jobs."""

    def __init__(self, tmp_path, args, shell=False):
        self.marker = uuid.uuid4().hex
        os.makedirs(str(tmp_path), exist_ok=True)
        self.logs = os.path.join(str(tmp_path), 'logs')
        self.out_path = os.path.join(str(tmp_path), 'launch.out')
        self.out = open(self.out_path, 'w')
        env = dict(os.environ, CPF_TEST_MARKER=self.marker)
        cmd = ['bash', 'scripts/launch.sh', '--quiet', '--log-dir', self.logs, *args]
        hup = dict(preexec_fn=_hup_default)
        if shell:
            pidfile = os.path.join(str(tmp_path), 'launch.pid')
            script = ' '.join(f"'{a}'" for a in cmd) + f' & echo $! > {pidfile}; wait $!'
            self.shell = subprocess.Popen(['bash', '-c', script], cwd=ROOT, stdout=self.out,
                                          stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env, **hup)
            assert wait_until(lambda: os.path.exists(pidfile) and open(pidfile).read().strip(), 10)
            self.pid = int(open(pidfile).read())
        else:
            self.shell = subprocess.Popen(cmd, cwd=ROOT, stdout=self.out, stderr=subprocess.STDOUT,
                                          stdin=subprocess.DEVNULL, env=env, **hup)
            self.pid = self.shell.pid

    def log(self, name):
        path = os.path.join(self.logs, f'{name}.log')
        return open(path).read() if os.path.exists(path) else ''

    def output(self):
        return open(self.out_path).read()

    def wait_running(self, timeout=120):
        """Until the sim logs that every UAV has answered."""
        ok = wait_until(lambda: 'every UAV has answered' in self.log('sim'), timeout)
        assert ok, self.output()[-3000:] + self.log('sim')[-2000:]

    def pids(self, *words):
        """The pids of the run's processes whose command line holds every word."""
        return [pid for pid, cmd in procs_with(self.marker) if all(w in cmd for w in words)]

    def alive(self):
        return procs_with(self.marker)

    def wait(self, timeout):
        return self.shell.wait(timeout)

    def close(self):
        """Stop whatever is left (SIGTERM to launch.sh, then SIGKILL to every marked process)."""
        if self.shell.poll() is None:
            try:
                os.kill(self.pid, signal.SIGTERM)
                self.shell.wait(30)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                pass
        kill_marked(self.marker)
        if self.shell.poll() is None:
            self.shell.kill()
            self.shell.wait(10)
        self.out.close()


def agent_command(uav_id):
    """The command line launch.sh starts agent uav_id with (to restart one by hand)."""
    return [os.path.join(INSTALL, 'cpf_agent', 'lib', 'cpf_agent', 'agent'), '--ros-args',
            '-p', f'uav_id:={uav_id}']


class Listener:
    """An rclpy node of the test's own (own context) that follows a running system: the newest
    /cpf/state (decoded by cpf_core.cdr) and every /uav<i>/status, by UAV and step.
    Spun only from the test's thread, inside spin_until."""

    def __init__(self, n=3, name='cpf_test_listener'):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from cpf_core import cdr
        from cpf_core.ros.qos import STATE_QOS
        from cpf_msgs.msg import AgentStatus, SystemState
        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.codec = cdr.SystemStateCodec()
        self.state = None
        self.states = 0
        self.nonfinite = 0              # states with a non-finite position or velocity
        self.status = {i: {} for i in range(1, n + 1)}
        self.node.create_subscription(SystemState, '/cpf/state', self._on_state, STATE_QOS, raw=True)
        for i in range(1, n + 1):
            self.node.create_subscription(AgentStatus, f'/uav{i}/status',
                                          lambda m, i=i: self.status[i].__setitem__(m.step, m), 100)

    def _on_state(self, raw):
        import numpy as np
        self.state = s = self.codec.decode(raw)
        self.states += 1
        if not (np.isfinite(s.p).all() and np.isfinite(s.v).all() and np.isfinite(s.load_p).all()):
            self.nonfinite += 1

    def spin_until(self, pred, timeout, what=''):
        import time
        deadline = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {timeout} s waiting for {what or pred}')
            self.executor.spin_once(timeout_sec=0.05)

    def spin_for(self, seconds):
        import time
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def t(self):
        """Sim time [s] of the newest state (-1 before any)."""
        return self.state.stamp if self.state is not None else -1.0

    def newest_status(self, i):
        return self.status[i][max(self.status[i])] if self.status[i] else None

    def coordination_errors(self, since_step):
        """{step: max_ij |gamma_i - gamma_j|} over the steps >= since_step at which every agent reported."""
        common = set.intersection(*(set(s) for s in self.status.values()))
        out = {}
        for k in sorted(common):
            if k >= since_step:
                g = [self.status[i][k].gamma for i in self.status]
                out[k] = max(g) - min(g)
        return out

    def coordination_error(self, since_step):
        """(max |gamma_i - gamma_j|, number of steps) over the steps >= since_step at which every
        agent reported."""
        errs = self.coordination_errors(since_step)
        return max(errs.values(), default=0.0), len(errs)

    def path_error(self, since_step, ids=None):
        return max((s.path_error for i in (ids or self.status) for k, s in self.status[i].items()
                    if k >= since_step), default=float('nan'))

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)


def recorded_run(tmp_path, name, args, timeout=600):
    """launch.sh with ``args``, recorded into tmp_path/name/bag; asserts exit 0 and returns
    (data, metrics, output) of cpf_tools.bagmetrics. Every process is stopped, even on failure."""
    from cpf_tools import bagmetrics
    run = Launch(tmp_path / name, ['--record', str(tmp_path / name / 'bag'), *args])
    try:
        rc = run.wait(timeout)
    finally:
        run.close()
    assert rc == 0, run.output()[-3000:]
    data = bagmetrics.load_bag(str(tmp_path / name / 'bag'))
    return data, bagmetrics.compute_metrics(data), run.output()
