"""The system spread over hosts: network namespaces on one bridge (scripts/hosts.sh), the sim and
the mission on host 1, each agent on its own host, discovering one another with Fast DDS's
multicast discovery over the bridge (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET).

Each run is scripts/launch.sh as a user starts it on every machine (`--nodes sim,mission
--record BAG` on host 1, `--nodes uav<i>` on host i + 1), in lockstep, in realtime, and in
lockstep with every host's link limited by `tc tbf` to a radio-like rate. Judged from the bag
(cpf_tools.bagmetrics): the issue-6 bounds that apply to a run of that length; every launch
exits 0 by itself at the end of the mission. The bytes per second of each host's link and the
real-time factor are measured and printed, not asserted; with CPF_HOSTS_RESULTS=FILE each run's
are also merged into FILE as JSON (analysis/multi_host.py makes docs/multi_host.md's table of them).

Skips only where namespaces cannot be made (not root, no `ip`, or `ip netns add` fails).
"""
import json
import os
import shutil
import signal
import subprocess
import threading
import time
import uuid

import numpy as np
import pytest

from cpf_testutil import ROOT
from cpf_tools import bagmetrics, targets
from launchutil import kill_marked

pytestmark = pytest.mark.system

HOSTS = 4                           # host 1: sim, mission, recorder; hosts 2..4: uav1..uav3
HOSTS_SH = os.path.join(ROOT, 'scripts', 'hosts.sh')
# the radio-like rate of the limited run, and its (short) sim duration. The link, not the CPU, sets
# the pace: a step, and the start-up, can wait longer than lockstep_timeout (startup_timeout) for a
# command that the link delays, and the sim waits for it (the agent is alive: cpf_sim.protocol),
# so the states are the lockstep states of an unlimited link, those of the in-process loop (issue
# 28: the same states at 250 kbit/s as at full rate). At 250 kbit/s a start-up takes about 40 s
# and a step 0.2-0.6 s (docs/multi_host.md), so the run is 0.5 s of sim time: it reaches no bound
# judged after t_settle (the full-rate runs do, and the in-process loop's whole missions), and its
# states are compared. (A start-up at that rate used to hang for ever now and then, before /uav<i>/cmd was
# transient_local: docs/multi_host.md.)
LIMIT_RATE = os.environ.get('CPF_HOSTS_TEST_RATE', '250kbit')
RUNS = {  # id: (extra launch.sh args of the sim host, sim duration [s], tbf rate or None)
    'lockstep': ((), 8.0, None),            # its states are the loop's: the loop's runs judge the cruise
    'realtime': (('--realtime',), 10.0, None),
    'lockstep-tbf': ((), float(os.environ.get('CPF_HOSTS_TEST_LIMITED_DURATION', '0.5')), LIMIT_RATE),
}
DEADLINE = 600.0                    # [s wall] per run; a deadline against a hang, not a timing assertion


def _run(args, timeout=60, env=None, check=True):
    r = subprocess.run(args, capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT,
                       stdin=subprocess.DEVNULL)
    if check:
        assert r.returncode == 0, f'{" ".join(args)} exited {r.returncode}:\n{r.stdout}\n{r.stderr}'
    return r


class Hosts:
    def __init__(self, prefix, k):
        self.prefix, self.k = prefix, k
        self.env = dict(os.environ, CPF_HOSTS_PREFIX=prefix)

    def ns(self, i):
        return f'{self.prefix}h{i}'

    def sh(self, *args, timeout=60, check=True):
        return _run(['bash', HOSTS_SH, *args], timeout=timeout, env=self.env, check=check)

    def namespaces(self):
        out = _run(['ip', 'netns', 'list']).stdout.split()
        return sorted(n for n in out if n == f'{self.prefix}br' or
                      (n.startswith(f'{self.prefix}h') and n[len(self.prefix) + 1:].isdigit()))

    def counters(self):
        """{host: (tx_bytes, rx_bytes)} of each host's eth0, read inside its namespace."""
        out = {}
        for i in range(1, self.k + 1):
            r = _run(['ip', '-n', self.ns(i), '-j', '-s', 'link', 'show', 'dev', 'eth0'], timeout=10)
            st = json.loads(r.stdout)[0]['stats64']
            out[i] = (st['tx']['bytes'], st['rx']['bytes'])
        return out


def _namespaces_possible():
    """None when namespaces can be made here, else the reason why not."""
    if os.geteuid() != 0:
        return 'network namespaces need root (this test runs as uid %d)' % os.geteuid()
    if shutil.which('ip') is None:
        return "no 'ip' command (iproute2)"
    probe = f'cpfprobe{uuid.uuid4().hex[:8]}'
    r = subprocess.run(['ip', 'netns', 'add', probe], capture_output=True, text=True, timeout=30)
    if r.returncode != 0:
        return f'`ip netns add` fails here: {r.stderr.strip()}'
    subprocess.run(['ip', 'netns', 'del', probe], capture_output=True, timeout=30, check=True)
    return None


@pytest.fixture(scope='module')
def hosts():
    why = _namespaces_possible()
    if why:
        pytest.skip(f'cannot make network namespaces: {why}')
    h = Hosts(f'cpft{uuid.uuid4().hex[:6]}', HOSTS)
    try:
        r = h.sh('up', str(HOSTS))
        print('\n' + r.stdout.strip())
        assert len(h.namespaces()) == HOSTS + 1
        # nothing can leave the namespaces: no route but the hosts' own /24
        for i in range(1, HOSTS + 1):
            routes = _run(['ip', '-n', h.ns(i), 'route', 'show']).stdout
            subnet = os.environ.get('CPF_HOSTS_SUBNET', '10.231.0')
            assert routes.strip().splitlines() == [routes.strip().splitlines()[0]], routes
            assert routes.startswith(f'{subnet}.0/24 dev eth0'), routes
        yield h
    finally:
        h.sh('down', timeout=120, check=False)
        left = h.namespaces()
        assert not left, f'hosts.sh down left {left}'


class HostLaunch:
    """scripts/launch.sh inside one host's namespace (through `hosts.sh exec`), with a marker in
    its environment so that every process it started can be found and killed."""

    def __init__(self, hosts, host, args, logdir, env):
        self.marker = uuid.uuid4().hex
        self.name = f'h{host}'
        os.makedirs(logdir, exist_ok=True)
        self.out_path = os.path.join(logdir, 'launch.out')
        self.out = open(self.out_path, 'w')
        cmd = ['bash', HOSTS_SH, 'exec', str(host), 'bash', 'scripts/launch.sh', '--quiet',
               '--log-dir', os.path.join(logdir, 'logs'), *args]
        self.p = subprocess.Popen(cmd, cwd=ROOT, stdout=self.out, stderr=subprocess.STDOUT,
                                  stdin=subprocess.DEVNULL,
                                  env=dict(env, CPF_HOSTS_PREFIX=hosts.prefix, CPF_TEST_MARKER=self.marker))

    def output(self):
        return open(self.out_path).read()

    def close(self):
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGTERM)     # launch.sh stops its nodes and exits
            try:
                self.p.wait(30)
            except subprocess.TimeoutExpired:
                pass
        kill_marked(self.marker)
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait(10)
        self.out.close()


class Sampler(threading.Thread):
    """Every host's link counters, every 0.5 s of wall time, stamped with time.time() (the
    recorder's bag time is time.time_ns(), so the counters can be cut at the stepping window)."""

    def __init__(self, hosts):
        super().__init__(daemon=True)
        self.hosts, self.samples, self.stop = hosts, [], threading.Event()
        self.error = None

    def run(self):
        while True:
            try:
                self.samples.append((time.time(), self.hosts.counters()))
            except Exception as e:  # noqa: BLE001 - reported by the test
                self.error = e
                return
            if self.stop.wait(0.5):
                self.samples.append((time.time(), self.hosts.counters()))
                return

    def rate(self, i, t0, t1):
        """(tx, rx) bytes/s of host i between wall times t0 and t1 (interpolated)."""
        ts = np.array([s[0] for s in self.samples])
        tx = np.array([s[1][i][0] for s in self.samples], dtype=float)
        rx = np.array([s[1][i][1] for s in self.samples], dtype=float)
        dt = t1 - t0
        return ((np.interp(t1, ts, tx) - np.interp(t0, ts, tx)) / dt,
                (np.interp(t1, ts, rx) - np.interp(t0, ts, rx)) / dt)

    def total(self, i):
        a, b = self.samples[0][1][i], self.samples[-1][1][i]
        return b[0] - a[0], b[1] - a[1]


def _same_states_as_the_loop(data, duration):
    """Every state in the bag is the in-process loop's of the same step, field by field (a recorder
    on the sim's host may match /cpf/state after the first steps: the steps it holds are compared)."""
    from cpf_core import cdr
    from cpf_tools.single_process import ClosedLoop
    loop, codec = ClosedLoop(duration=duration), cdr.SystemStateCodec()
    row = {int(k): r for r, k in enumerate(data['step'])}
    # at least 100 states (a recorder matched late here once, at step 311 of 800), and 90 % of a short run's
    assert len(row) > min(100, 0.9 * loop.end_step) and max(row) == loop.end_step, sorted(row)[:3]
    for k in range(loop.end_step + 1):
        s = codec.decode(loop.state_bytes())
        for key, got in (('uav_pos', s.p), ('uav_vel', s.v), ('tension', s.tension), ('load_pos', s.load_p),
                         ('load_vel', s.load_v), ('commanded_force', s.commanded_force)):
            assert k not in row or np.array_equal(data[key][row[k]], got), f'{key} differs at step {k}'
        if k < loop.end_step:
            loop.step()


def _kb(x):
    return f'{x / 1000:.1f}'


@pytest.mark.parametrize('run', list(RUNS))
def test_system_over_hosts(hosts, tmp_path, run):
    extra, duration, rate = RUNS[run]
    hosts.sh('rate', rate or 'none')
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
               ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID') or str(20 + os.getpid() % 80))
    env.pop('ROS_LOCALHOST_ONLY', None)
    env.pop('ROS_STATIC_PEERS', None)
    bag = str(tmp_path / 'bag')
    launches = []
    sampler = Sampler(hosts)
    sampler.start()
    t_start = time.time()
    try:
        # the agents first, each on its own host: the recorder on host 1 then matches them all
        # before launch.sh starts the sim
        agents = [HostLaunch(hosts, i + 1, ['--nodes', f'uav{i}'], str(tmp_path / f'uav{i}'), env)
                  for i in (1, 2, 3)]
        launches += agents
        core = HostLaunch(hosts, 1, ['--nodes', 'sim,mission', '--duration', str(duration),
                                     '--record', bag, *extra], str(tmp_path / 'core'), env)
        launches.append(core)
        deadline = time.monotonic() + DEADLINE
        core_done = None
        while time.monotonic() < deadline:
            if all(la.p.poll() is not None for la in launches):
                break
            if any(la.p.poll() not in (None, 0) for la in launches):
                break                                   # one failed: no use waiting for the rest
            if core.p.poll() == 0:
                core_done = core_done or time.monotonic()
                if time.monotonic() > core_done + 60:
                    break                               # the agents did not finish with the sim
            time.sleep(0.2)
        t_end = time.time()
    finally:
        sampler.stop.set()
        sampler.join(30)
        for la in launches:
            la.close()
    outs = {la.name: la.output() for la in launches}
    report = '\n'.join(f'--- {n}:\n{o[-2500:]}' for n, o in outs.items())
    assert sampler.error is None, sampler.error
    # every launch ended by itself, with 0: the sim host at the end of the mission, each agents-only
    # launch when the sim announced the end (SystemState.finished)
    assert core.p.returncode == 0, f'the sim host\'s launch.sh exited {core.p.returncode}\n{report}'
    assert 'mission complete' in outs['h1'], report
    for a in agents:
        assert a.p.returncode == 0, f'{a.name}\'s launch.sh exited {a.p.returncode}\n{report}'
        assert 'every agent finished' in outs[a.name], report

    # the bag: the whole run, every UAV, and the bounds that apply to a run of this length
    data = bagmetrics.load_bag(bag)
    m = bagmetrics.compute_metrics(data)
    summary = json.dumps({k: v for k, v in bagmetrics.to_jsonable(m).items() if k != 'graphs'})[:3000]
    assert data['t'][-1] == pytest.approx(duration, abs=0.011), summary
    assert [int(i) for i in data['ids']] == [1, 2, 3]
    assert sorted(int(i) for i in data['status']) == [1, 2, 3], 'a UAV is missing from the bag'
    # the paper's bounds that a run of this length reaches (acceleration after 5 s, the cruise); a run
    # no longer than t_settle reaches none (lockstep-tbf: its states are the loop's, below)
    reached = [t for t in targets.PAPER if m['cruise_samples'] > 0 or 'cruise' not in t.key]
    if duration > m['t_settle']:
        assert targets.check(m, [t for t in reached if m['accel_samples'] > 0 or 'accel' not in t.key]) == [], summary
    if '--realtime' not in extra:
        # lockstep, whatever the link: every state is the in-process loop's (no command held)
        assert m['stale_commands'] == 0, summary
        _same_states_as_the_loop(data, duration)

    # measured, not asserted: bytes/s per host while the sim stepped, the real-time factor
    t0, t1 = data['recv_ns'][0] * 1e-9, data['recv_ns'][-1] * 1e-9
    rtf = m['real_time_factor']
    role = {1: 'sim+mission+recorder', 2: 'uav1', 3: 'uav2', 4: 'uav3'}
    lines = [f'[hosts] {run}: {rate or "no rate limit"}; discovery: Fast DDS multicast over the bridge '
             f'(ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, ROS_DOMAIN_ID={env["ROS_DOMAIN_ID"]})',
             f'[hosts]   sim {m["t_end"] - m["t_start"]:.2f} s in {t1 - t0:.2f} s of wall time: '
             f'real-time factor {rtf:.3f}; whole run (start-up, discovery, stop) {t_end - t_start:.1f} s',
             f'[hosts]   coordination error {m["coordination_error_max"]:.2e} m, path error '
             f'{m["path_error_max"]:.4f} m, wire residual {m["wire_residual_max"]:.1e} m, '
             f'stale commands {m["stale_commands"]}']
    per_host = []
    for i in range(1, HOSTS + 1):
        tx, rx = sampler.rate(i, t0, t1)
        ttx, trx = sampler.total(i)
        per_host.append({'host': i, 'role': role[i], 'tx_bytes_per_s': tx, 'rx_bytes_per_s': rx})
        lines.append(f'[hosts]   h{i} ({role[i]}): tx {_kb(tx)} kB/s, rx {_kb(rx)} kB/s while stepping; '
                     f'whole run tx {_kb(ttx)} kB, rx {_kb(trx)} kB')
    if rate:
        fits = 'yes' if rtf >= 1.0 else 'no'
        lines.append(f'[hosts]   lockstep fits {rate}: {fits} (real-time factor {rtf:.3f}; the link, '
                     f'not the CPU, bounds each step)')
    print('\n' + '\n'.join(lines))
    if os.environ.get('CPF_HOSTS_RESULTS'):     # analysis/multi_host.py: its table in docs/multi_host.md
        _save_result(os.environ['CPF_HOSTS_RESULTS'], {
            'run': run, 'rate': rate, 'realtime': '--realtime' in extra, 'duration': duration,
            'real_time_factor': rtf, 'stale_commands': int(m['stale_commands']),
            'stepping_wall_s': t1 - t0, 'run_wall_s': t_end - t_start, 'hosts': per_host,
            'commit': _run(['git', 'rev-parse', '--short', 'HEAD']).stdout.strip(),
            'date': time.strftime('%Y-%m-%d')})


def _save_result(path, result):
    """Merge ``result`` into the JSON list of runs at ``path`` (a run already there is replaced, in its place)."""
    runs = {}
    if os.path.exists(path) and os.path.getsize(path):
        with open(path) as f:
            runs = {r['run']: r for r in json.load(f)}
    runs[result['run']] = result
    with open(path, 'w') as f:
        json.dump(list(runs.values()), f, indent=1)
