"""Live progress and a one-screen summary of a running CPF system (used by scripts/launch.sh).

    monitor --uavs N [--summary FILE] [--quiet]        (or: ros2 run cpf_tools monitor --uavs N)

It listens (best effort, so it never slows the lockstep) to /cpf/state, /cpf/mission and every
/uav<i>/status, prints a progress line about once a second, and on SIGINT or SIGTERM writes the
summary to --summary (and stdout).

The coordination error is judged from the gammas in the agents' statuses, compared step by step
(the agents publish them every 0.1 s of sim time, at the same steps); the per-step gammas are
in /uav<i>/gamma and in a recorded bag (cpf_tools.bagmetrics judges from every step). The
state (one message per step) is taken raw and decoded with cpf_core.cdr, much cheaper than
rclpy's message objects (bench/profile_notes.md, 2026-12-13).
"""
import argparse
import math
import signal
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from cpf_core import cdr
from cpf_core.ros.spin import exit_with_parent, make_executor, spin, teardown
from cpf_msgs.msg import AgentStatus, Mission, SystemState

SETTLE = 5.0  # [s] coordination/path errors are judged from this sim time on
RESIDUAL_BOUND = 1e-6  # [m] a larger wire residual is not a state of the modelled system
COORD_BOUND = 0.01  # [m] the paper scenario's coordination bound (tests/test_e2e.py)
SLACK_SETTLE = 2.0  # [s] slack transitions from this sim time on are flagged on the live line (the start transient may have some)


class Monitor(Node):
    def __init__(self, n, quiet):
        super().__init__('cpf_monitor')
        self.slack_at_settle = None   # slack_transitions when sim time reached SLACK_SETTLE
        self.warned = set()           # --quiet: the kinds of warning printed once (progress)
        self.n = n
        self.quiet = quiet
        be = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.codec = cdr.SystemStateCodec()
        self.create_subscription(SystemState, '/cpf/state', self.on_state, be, raw=True)
        self.create_subscription(Mission, '/cpf/mission', self.on_mission, latched)
        self.gamma = {}          # id -> newest gamma
        self.by_step = {}        # step -> {id: gamma}, until every UAV's gamma for it is in
        self.coord_now = math.nan
        self.path_err = {}
        self.last_status = {}    # id -> newest AgentStatus (its gamma counters)
        for i in range(1, n + 1):
            self.create_subscription(AgentStatus, f'/uav{i}/status', self.on_status, be)
        self.gamma_end = math.nan
        self.t_sim = 0.0
        self.t0_wall = None
        self.t0_sim = None
        self.t_last_wall = None
        self.last_state = None
        self.steps = 0
        self.worst_coord = 0.0
        self.worst_path = 0.0
        self.max_residual = 0.0
        self.tension_sum = 0.0
        self.tension_n = 0
        self.last_print = 0.0
        self.create_timer(1.0, self.progress, clock=rclpy.clock.Clock())  # wall clock

    def on_mission(self, msg):
        self.gamma_end = msg.gamma_end

    def note_gamma(self, uid, step, t, gamma):
        """gamma [m] of UAV uid at step (sim time t [s])."""
        if not math.isfinite(gamma):
            return
        self.gamma[uid] = gamma
        row = self.by_step.setdefault(step, {})
        row[uid] = gamma
        if len(row) == self.n:  # compare gammas of one and the same step
            g = row.values()
            self.coord_now = max(g) - min(g)
            if t >= SETTLE:
                self.worst_coord = max(self.worst_coord, self.coord_now)
            for k in [k for k in self.by_step if k <= step]:
                del self.by_step[k]
        if len(self.by_step) > 1000:  # a silent UAV: do not grow without bound
            for k in sorted(self.by_step)[:500]:
                del self.by_step[k]

    def on_status(self, msg):
        self.path_err[msg.uav_id] = msg.path_error
        self.last_status[msg.uav_id] = msg
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        if t >= SETTLE and math.isfinite(msg.path_error):
            self.worst_path = max(self.worst_path, msg.path_error)
        self.note_gamma(msg.uav_id, msg.step, t, msg.gamma)

    def coord_error(self):
        return self.coord_now

    def on_state(self, raw):
        now = time.monotonic()
        try:
            msg = self.codec.decode(raw)
        except cdr.CdrError:
            return
        self.t_sim = msg.stamp
        if self.t0_wall is None and msg.step > 0:
            self.t0_wall, self.t0_sim = now, self.t_sim
        self.last_state = msg
        if self.slack_at_settle is None and msg.stamp >= SLACK_SETTLE:
            self.slack_at_settle = msg.counters[0]
        self.t_last_wall = now
        self.steps += 1
        self.max_residual = max(self.max_residual, msg.max_residual)
        self.tension_sum += float(msg.tension.sum())
        self.tension_n += msg.n

    def rtf(self):
        if self.t0_wall is None:
            return math.nan
        # up to the arrival of the newest state, not to now: the summary is written after the end
        wall = self.t_last_wall - self.t0_wall
        return (self.t_sim - self.t0_sim) / wall if wall > 0 else math.nan

    def progress(self):
        if self.last_state is None:
            return
        if self.quiet:
            # the progress line is off, but a run that falls behind or chatters says so, once each
            for kind in ('LATE', 'SLACK', 'DIVERGED'):
                part = next((p for p in self.lateness().split('  ') if p.startswith(kind)), '')
                if part and kind not in self.warned:
                    self.warned.add(kind)
                    print(f'[monitor] WARNING at t = {self.t_sim:.2f} s: {part}', flush=True)
            return
        g = self.gamma.values()
        gm = sum(g) / len(g) if g else math.nan
        pct = 100.0 * gm / self.gamma_end if self.gamma_end and math.isfinite(self.gamma_end) else math.nan
        pe = max(self.path_err.values()) if self.path_err else math.nan
        print(f'[monitor] t={self.t_sim:7.2f} s  gamma={gm:7.2f}/{self.gamma_end:.2f} m ({pct:5.1f}%)  '
              f'RTF={self.rtf():5.1f}x  coord err={self.coord_error():.2e} m (worst after {SETTLE:.0f} s '
              f'{self.worst_coord:.2e})  path err={pe:.3f} m{self.lateness()}', flush=True)

    def verdict(self) -> str:
        """'ok' or the problems of the run so far (_problems)."""
        s = self.last_state
        slack_after = s.counters[0] - self.slack_at_settle if self.slack_at_settle is not None else 0
        skipped = sum(m.states_skipped for m in self.last_status.values()) if self.last_status else 0
        coord = self.worst_coord if math.isfinite(self.worst_coord) else math.inf
        found = _problems(slack_after, self.max_residual, coord, s.counters[4], skipped, s.counters[6])
        return '; '.join(found) if found else 'ok (no chatter, residual and coordination within bounds, no late command)'

    def lateness(self) -> str:
        """The live warning part of the line: late commands, paced steps, skipped states, slack
        (empty while none of them has happened)."""
        s = self.last_state
        if s is None:
            return ''
        slack, late, paced = s.counters[0], s.counters[4], s.counters[5]
        skipped = sum(m.states_skipped for m in self.last_status.values()) if self.last_status else 0
        parts = []
        if late or paced or skipped:
            age = int(s.age.max()) if s.age is not None and len(s.age) else 0
            parts.append(f'LATE: {late} commands, {paced} paced steps, {skipped} states skipped, '
                         f'command age {age} steps')
        if self.slack_at_settle is not None and slack > self.slack_at_settle:
            parts.append(f'SLACK: {slack - self.slack_at_settle} transitions after {SLACK_SETTLE:g} s')
        if not self.worst_coord < COORD_BOUND or not self.max_residual < RESIDUAL_BOUND:
            parts.append(f'DIVERGED: coordination error {self.worst_coord:.2g} m, wire residual '
                         f'{self.max_residual:.2g} m')
        return ('  ' + '  '.join(parts)) if parts else ''

    def summary(self):
        s = self.last_state
        lines = ['', '==== CPF run summary ====']
        if s is None:
            lines.append('no state received from /cpf/sim')
            return '\n'.join(lines) + '\n'
        lines += [
            f'simulated time           {self.t_sim:.2f} s ({s.step} steps, {s.n} UAVs)',
            f'real-time factor         {self.rtf():.1f}x',
            f'mission progress (gamma) {sum(self.gamma.values()) / max(len(self.gamma), 1):.2f} / {self.gamma_end:.2f} m',
            f'coordination error       now {self.coord_error():.2e} m, worst after {SETTLE:.0f} s {self.worst_coord:.2e} m',
            f'path-following error     worst after {SETTLE:.0f} s {self.worst_path:.4f} m',
            f'load speed (last)        {math.sqrt(sum(float(c) ** 2 for c in s.load_v)):.3f} m/s',
            f'mean wire tension        {self.tension_sum / max(self.tension_n, 1):.3f} N',
            f'max wire residual        {self.max_residual:.2e} m',
            f'slack transitions        {s.counters[0]}',
            f'commands rejected/saturated/stale  {s.counters[1]} / {s.counters[2]} / {s.counters[3]}',
            f'latency                  {_latency_text(s)}; late commands {s.counters[4]}, '
            f'paced steps {s.counters[5]}' + (' (realtime ran below 1x to keep every command on time)'
                                              if s.counters[5] else ''),
        ]
        lines.append(f'verdict                  {self.verdict()}')
        if self.last_status and self.t_sim > 0:
            st = [self.last_status[i] for i in sorted(self.last_status)]
            lines.append(f'agents behind            states skipped {sum(m.states_skipped for m in st)}; slowest '
                         f'answer {1e3 * max(m.compute_time for m in st):.1f} ms (of the last statuses)')
            rates = ', '.join(f'{m.uav_id}: {m.gammas_sent / self.t_sim:.1f}' for m in st)
            lines += [f'gamma messages per s     sent per agent {rates}',
                      f'gamma received/dropped   {sum(m.gammas_received for m in st)} / '
                      f'{sum(m.gammas_dropped for m in st)} (dropped by the link model)']
        return '\n'.join(lines) + '\n'


def _problems(slack_after: int, residual: float, coord: float, late: int, skipped: int, breaks: int) -> list:
    """What a run's numbers say went wrong (empty: nothing)."""
    out = []
    if breaks:
        out.append(f'OUTSIDE THE MODEL at {breaks} steps (the reasons are in the sim log)')
    if slack_after:
        out.append(f'WIRES CHATTERED: {slack_after} slack transitions after {SLACK_SETTLE:g} s')
    if not residual < RESIDUAL_BOUND:
        out.append(f'PHYSICS LEFT ITS MODEL: wire residual {residual:.2g} m')
    if not coord < COORD_BOUND:
        out.append(f'DIVERGED: coordination error {coord:.2g} m after {SETTLE:g} s')
    if late:
        out.append(f'LATE: {late} commands acted later than their latency')
    if skipped:
        out.append(f'BEHIND: the agents skipped {skipped} states')
    return out


def _latency_text(s) -> str:
    lat = sorted(set(int(x) for x in s.latency)) if s.latency is not None and len(s.latency) else [0]
    return f'{lat[0]} steps' if len(lat) == 1 else f'{lat[0]}..{lat[-1]} steps'


def main(argv=None):
    ap = argparse.ArgumentParser(prog='monitor', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--uavs', type=int, required=True, help='number of UAVs to listen to')
    ap.add_argument('--summary', help='write the summary to this file at the end')
    ap.add_argument('--quiet', action='store_true', help='no progress lines (a run that falls behind or whose '
                                                             'wires chatter is still reported, once)')
    args = ap.parse_args(argv)
    rclpy.init()
    node = Monitor(args.uavs, args.quiet)

    def finish(*_):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, finish)
    executor = make_executor()
    executor.add_node(node)
    try:
        exit_with_parent()  # SIGTERM, hence the summary, when launch.sh dies
        spin(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        text = node.summary()
        if args.summary:
            with open(args.summary, 'w') as f:
                f.write(text)
        teardown(executor, [node])


if __name__ == '__main__':
    sys.exit(main())
