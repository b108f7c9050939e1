"""Messages received per lockstep step by the system's processes, and lockstep speed with recording.

    python bench/messages.py [--quick] [--out bench/results]

For each case it runs scripts/launch.sh --record in lockstep, asks the ROS graph (while the run
flies) how many subscriptions of the system's own nodes each topic has (the recorder and this
probe excluded), counts each topic's messages in the bag, and reports

    receptions per step = sum over topics (messages in the bag x subscriptions) / steps,

over the whole run and over cruise. (The real-time factor of the same runs, from the bag's receive
times, stays in the JSON as 'bag_rtf'; the report's RTF with recording on is lockstep.py's, beside
its baseline.) Cases: N = 3 complete with the default event-triggered gamma and with
gamma on every step (--comm-threshold 0); N = 12 complete and ring (--compose-agents). The
"before" column adds what the agents and the mission node received before they stopped taking
/clock (one /clock per step each), to the every-step run. Writes messages.json to --out.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import _common

ROOT = _common.ROOT
CASES = [('N=3 complete, default (event-triggered)', 3, []),
         ('N=3 complete, gamma every step', 3, ['--comm-threshold', '0']),
         ('N=12 complete, default', 12, ['--compose-agents']),
         ('N=12 ring, default', 12, ['--compose-agents', '--graph', 'ring'])]


def subscriptions(node, topics, skip=('cpf_recorder', 'cpf_messages_probe')) -> dict:
    return {t: sum(1 for e in node.get_subscriptions_info_by_topic(t) if not e.node_name.startswith(skip))
            for t in topics}


def run_case(label, n, args, work, duration):
    import rclpy
    from cpf_tools import bagmetrics
    bag = os.path.join(work, label.replace(' ', '_').replace(',', '').replace('=', ''), 'bag')
    logs = os.path.join(os.path.dirname(bag), 'logs')
    p = subprocess.Popen(['bash', os.path.join(ROOT, 'scripts', 'launch.sh'), '--quiet', '--uavs', str(n),
                          '--duration', f'{duration:g}', '--record', bag, '--log-dir', logs, *args],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('cpf_messages_probe', context=ctx)
    topics = ['/clock', '/cpf/state', '/cpf/mission', '/cpf/comm_graph', '/cpf/markers'] + \
        [f'/uav{i}/{k}' for i in range(1, n + 1) for k in ('cmd', 'gamma', 'status')]
    subs = {}
    try:
        deadline = time.monotonic() + 300
        sim_log = os.path.join(logs, 'sim.log')
        while time.monotonic() < deadline and p.poll() is None:
            if os.path.exists(sim_log) and 'every UAV has answered' in open(sim_log).read():
                break
            time.sleep(0.2)
        time.sleep(2.0)                              # discovery settles
        subs = subscriptions(node, topics)
        rc = p.wait(1200)
    finally:
        if p.poll() is None:
            p.terminate()
            p.wait(30)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    if rc != 0:
        raise RuntimeError(f'{label}: launch.sh exited {rc}; logs in {logs}')
    counts, cruise_counts = bag_counts(bag)
    data = bagmetrics.load_bag(bag)
    m = bagmetrics.compute_metrics(data)
    steps = len(data['step'])
    per_step = sum(counts.get(t, 0) * subs.get(t, 0) for t in topics) / steps
    cw = m['cruise_window']
    cruise_steps = (cw[1] - cw[0]) / data['dt'] if cw else float('nan')
    per_step_cruise = sum(cruise_counts.get(t, 0) * subs.get(t, 0) for t in topics) / cruise_steps if cw else None
    return {'label': label, 'n': n, 'args': args, 'subscriptions': subs, 'messages': counts, 'steps': steps,
            'receptions_per_step': per_step, 'receptions_per_step_cruise': per_step_cruise,
            'before_per_step': (per_step + (n + 1) * counts.get('/clock', 0) / steps
                                if args == ['--comm-threshold', '0'] else None),
            'bag_rtf': m['real_time_factor'],
            'coordination_error_max': m['coordination_error_max'], 'path_error_max': m['path_error_max'],
            'slack_transitions': m['slack_transitions']}


def bag_counts(bag):
    """{topic: messages} over the run and over the cruise window (by the messages' header stamps)."""
    from pathlib import Path
    from rosbags.highlevel import AnyReader
    from cpf_tools import bagmetrics
    cw = bagmetrics.compute_metrics(bagmetrics.load_bag(bag))['cruise_window']
    counts, cruise = {}, {}
    with AnyReader([Path(bag)]) as r:
        for c, _, raw in r.messages():
            counts[c.topic] = counts.get(c.topic, 0) + 1
            if cw is None:
                continue
            msg = r.deserialize(raw, c.msgtype)
            h = getattr(msg, 'header', None)
            t = (h.stamp.sec + 1e-9 * h.stamp.nanosec) if h is not None else \
                (msg.clock.sec + 1e-9 * msg.clock.nanosec if hasattr(msg, 'clock') else None)
            if t is not None and cw[0] <= t <= cw[1]:
                cruise[c.topic] = cruise.get(c.topic, 0) + 1
    return counts, cruise


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--out', default='messages.json', help='file name in bench/results (or a path)')
    ap.add_argument('--quick', action='store_true', help='N = 3 only, 25 s')
    ap.add_argument('--duration', type=float, default=30.0, help='sim seconds per run (acceleration + cruise)')
    a = ap.parse_args(argv)
    run = _common.run_info(a)
    cases = CASES[:2] if a.quick else CASES
    out = []
    with tempfile.TemporaryDirectory(prefix='cpf-messages-') as work:
        for label, n, args in cases:
            r = run_case(label, n, args, work, 25.0 if a.quick else a.duration)
            out.append(r)
            cruise = r['receptions_per_step_cruise']
            print(f'[messages] {label}: {r["receptions_per_step"]:.2f} receptions per step '
                  f'({cruise:.2f} in cruise)', file=sys.stderr, flush=True)
    tab = _common.table(['case', 'receptions/step', 'in cruise', 'before', 'coordination err. [m]', 'slack'],
                        [[r['label'], r['receptions_per_step'], r['receptions_per_step_cruise'],
                          r['before_per_step'], r['coordination_error_max'], r['slack_transitions']] for r in out])
    print(tab)
    print('wrote', _common.write_json(a.out, {'benchmark': 'receptions per lockstep step', 'quick': a.quick,
                                              'rows': out, 'table': tab}, run))
    return 0


if __name__ == '__main__':
    sys.exit(main())
