"""A run of the in-process loop as the data of its lockstep bag: what a whole-mission target is
checked on, where it is cheapest to check it.

    from cpf_tools import bagmetrics, loop_data
    data = loop_data.run(scenario='config/pickup.yaml')       # ClosedLoop's keyword arguments
    m = bagmetrics.compute_metrics(data)

``run`` steps ``cpf_tools.single_process.ClosedLoop`` to the end of the run (and its last answers,
``finish``) and returns the dict that ``cpf_tools.bagmetrics.load_bag`` gives for a lockstep bag
of the same run (``scripts/launch.sh ... --record``), with the same keys, shapes, dtypes and values
(tests/test_loop_data_equals_bag.py compares them field by field on live systems):

* the states: ``loop.state_bytes()`` of every step, decoded by ``cpf_core.cdr.SystemStateCodec``
  (the bytes the sim publishes: the loop gives a lockstep bag's states byte for byte), into the
  fields the bag reader takes, times from the header stamps as the bag reader computes them;
* ``gamma``: every agent's broadcasts (``loop.broadcasts``, the first of each tag, as the reader);
* ``status``: what each agent's runtime sends on /uav<i>/status (``loop.statuses``: the fields
  cpf_agent.runtime.AgentRuntime gives its node, with the node's default status_period);
* ``cmd`` (``read_commands``): every answered command (the Answer's force and yaw rate);
* ``mission`` and ``graphs``: the Mission and CommGraph messages the mission node publishes at the
  start of the run (revision 1, stamped 0), converted as the bag reader converts them;
* ``topics``: {topic: (msgtype, count)} of the messages above.

What only wall time gives is not the bag's: ``recv_ns`` is the sim time of each state (so
``real_time_factor`` is 1 and ``wall_duration`` the sim duration), a status's ``compute_time`` is
NaN, a graph's ``t_recv`` is 0 (received before the first state), and the topics hold no /clock
and count each state once (a bag also holds the republished step 0). These are the wall-clock
keys (bagmetrics.WALL_CLOCK_KEYS): every other metric of compute_metrics is the bag's.
"""
from __future__ import annotations

import math

import numpy as np

from cpf_core import cdr
from cpf_core.graph import graph_from_spec
from cpf_tools import bag_read
from cpf_tools.single_process import ClosedLoop

# the status series of load_bag, in its order
STATUS_FIELDS = ('t', 'path_error', 'yaw_error', 'eta', 'v_tilde', 'stale_steps', 'ignored_gammas', 'state',
                 'gamma', 'gammas_sent', 'gammas_received', 'gammas_dropped', 'states_skipped', 'compute_time',
                 'transition', 'phase', 'phase_time')
_MSGTYPES = {'state': 'cpf_msgs/msg/SystemState', 'mission': 'cpf_msgs/msg/Mission',
             'comm_graph': 'cpf_msgs/msg/CommGraph', 'gamma': 'cpf_msgs/msg/PathParameter',
             'status': 'cpf_msgs/msg/AgentStatus', 'cmd': 'cpf_msgs/msg/ForceCommand'}


def stamp_s(ns: int) -> float:
    """A header stamp [s] as the bag reader computes it: sec + 1e-9 nanosec (not ns * 1e-9)."""
    sec, nsec = divmod(int(ns), 10 ** 9)
    return sec + 1e-9 * nsec


def run(read_commands: bool = False, on_state=None, **kw) -> dict:
    """The bag data (module doc) of ``ClosedLoop(**kw)`` run to its end. ``on_state(raw)``, if
    given, is called with each step's state bytes, in step order (e.g. a digest of the run)."""
    loop = ClosedLoop(**kw)
    rec = _Recorder(loop, read_commands, on_state)
    rec.state()
    while loop.state.step < loop.end_step:
        loop.step()
        rec.answers(loop.state.step - 1)
        rec.state()
    loop.finish()
    rec.answers(loop.end_step)
    return rec.data()


class _Recorder:
    def __init__(self, loop: ClosedLoop, read_commands: bool, on_state=None):
        self.loop, self.read_commands, self.on_state = loop, read_commands, on_state
        self.codec = cdr.SystemStateCodec()
        self.states = []
        self.cmd = {a.uid: {} for a in loop.agents}
        self.seen = {a.uid: None for a in loop.agents}        # the Answer last recorded

    def state(self) -> None:
        raw = self.loop.state_bytes()
        if self.on_state is not None:
            self.on_state(raw)
        self.states.append(self.codec.decode(raw))

    def answers(self, k: int) -> None:
        """The command each agent sent for state k (the loop has just answered it)."""
        msg = self.states[k]
        for a in self.loop.agents:
            ans = a.last
            if ans is None or ans is self.seen[a.uid]:
                continue                             # silent: dead or left the team
            self.seen[a.uid] = ans
            if self.read_commands:
                self.cmd[a.uid][k] = (stamp_s(msg.stamp_ns), *ans.force, ans.yaw_rate)

    def statuses(self) -> dict:
        """{uid: {step: row}} of the runtimes' statuses (a later one of a step replaces it, as in a
        bag read by step); compute_time is wall time, NaN here."""
        out = {}
        for uid, sent in self.loop.statuses.items():
            rows = out[uid] = {}
            for s in sent:
                rows[int(s['step'])] = (stamp_s(s['stamp_ns']), *(s[f] for f in STATUS_FIELDS[1:13]), math.nan,
                                        *(s[f] for f in STATUS_FIELDS[14:]), list(s['lost']), str(s['phase_reason']))
        return out

    def data(self) -> dict:
        loop, rows = self.loop, self.states
        self.status = self.statuses()
        n = loop.n

        def col(f, dtype=float, shape=()):
            return np.array([f(s) for s in rows], dtype=dtype).reshape((-1, *shape))

        counters = {name: col(lambda s, j=j: s.counters[j], np.int64).reshape(-1)
                    for j, name in enumerate(cdr.COUNTER_FIELDS)}
        ns = col(lambda s: s.stamp_ns, np.int64).reshape(-1)
        d = {
            'step': col(lambda s: s.step, np.int64).reshape(-1), 't': np.array([stamp_s(x) for x in ns]),
            'recv_ns': ns, 'dt': float(rows[-1].dt), 'mode': int(rows[-1].mode),
            'ids': np.array(rows[0].ids, dtype=int), 'n_uavs': n,
            'uav_pos': col(lambda s: s.p, shape=(n, 3)), 'uav_vel': col(lambda s: s.v, shape=(n, 3)),
            'cable_force': col(lambda s: s.cable_force, shape=(n, 3)),
            'commanded_force': col(lambda s: s.commanded_force, shape=(n, 3)),
            'tension': col(lambda s: s.tension, shape=(n,)), 'taut': col(lambda s: s.taut, bool, (n,)),
            'residual': col(lambda s: s.residual, shape=(n,)), 'thrust': col(lambda s: s.thrust, shape=(n,)),
            'command_stale': col(lambda s: s.stale, bool, (n,)),
            'command_saturated': col(lambda s: s.saturated, bool, (n,)),
            'load_pos': col(lambda s: s.load_p, shape=(3,)), 'load_vel': col(lambda s: s.load_v, shape=(3,)),
            'load_acc': col(lambda s: s.load_a, shape=(3,)),
            'max_residual': col(lambda s: s.max_residual).reshape(-1),
            **{k: counters[k] for k in ('slack_transitions', 'rejected_commands', 'saturated_commands',
                                         'stale_commands', 'late_commands', 'paced_steps', 'model_breaks')},
            'command_latency': col(lambda s: s.latency, np.int64, (n,)),
            'command_age': col(lambda s: s.age, np.int64, (n,)),
            'fault': col(lambda s: s.fault, np.uint8, (n,)), 'released': col(lambda s: s.released, bool, (n,)),
            'released_at': col(lambda s: s.released_at, shape=(n,)), 'rejected_faults': counters['rejected_faults'],
            'finished': col(lambda s: s.finished, bool).reshape(-1),
            'uav_on_ground': col(lambda s: s.on_ground, bool, (n,)),
            'uav_normal_force': col(lambda s: s.normal_force, shape=(n,)),
            'uav_contact_events': col(lambda s: s.contact_events, np.int64, (n,)),
            'load_on_ground': col(lambda s: s.load_on_ground, bool).reshape(-1),
            'load_sliding': col(lambda s: s.load_sliding, bool).reshape(-1),
            'load_normal_force': col(lambda s: s.load_normal_force).reshape(-1),
            'load_friction': col(lambda s: s.load_friction_force, shape=(3,)),
            'load_contact_events': col(lambda s: s.load_contact_events, np.int64).reshape(-1),
            'contact_events': counters['contact_events'],
            'uav_push': col(lambda s: s.external_force, shape=(n, 3)),
            'uav_wind': col(lambda s: s.wind, shape=(n, 3)), 'uav_drag': col(lambda s: s.drag_force, shape=(n, 3)),
            'load_push': col(lambda s: s.load_external_force, shape=(3,)),
            'load_wind': col(lambda s: s.load_wind, shape=(3,)), 'load_drag': col(lambda s: s.load_drag_force, shape=(3,)),
            'load_quat': col(lambda s: s.load_q, shape=(4,)), 'load_rate': col(lambda s: s.load_w, shape=(3,)),
        }
        d['topics'] = self._topics()
        d['attached'] = ~d['released']
        d['gamma'] = {i: _series({tag: (stamp_s(ns_), g, gd) for tag, (ns_, g, gd, _) in sent.items()},
                                 ('t', 'gamma', 'gamma_dot'))
                      for i, sent in sorted(loop.broadcasts.items()) if sent}
        d['status'] = {}
        for i, st in sorted(self.status.items()):
            if not st:
                continue
            s = d['status'][i] = _series(st, STATUS_FIELDS)
            s['lost'] = list(st[max(st)][-2])
            s['phase'] = s['phase'].astype(int)
            s['phase_reason'] = [st[k][-1] for k in sorted(st)]
        if self.read_commands:
            d['cmd'] = {i: _series(c, ('t', 'fx', 'fy', 'fz', 'yaw_rate')) for i, c in sorted(self.cmd.items()) if c}
        d['mission'], d['graphs'] = start_messages(loop.scn, loop.spec)
        return d

    def _topics(self) -> dict:
        out = {'/cpf/state': (_MSGTYPES['state'], len(self.states)), '/cpf/mission': (_MSGTYPES['mission'], 1),
               '/cpf/comm_graph': (_MSGTYPES['comm_graph'], 1)}
        for a in self.loop.agents:
            for kind, n in (('gamma', len(self.loop.broadcasts[a.uid])), ('status', len(self.status[a.uid])),
                            ('cmd', len(self.cmd[a.uid]) if self.read_commands else 0)):
                if n:
                    out[f'/uav{a.uid}/{kind}'] = (_MSGTYPES[kind], n)
        return out


def _series(d: dict, names) -> dict:
    """load_bag's series of one agent's messages {step: row}: by step, one float array per name."""
    ks = sorted(d)
    out = {'step': np.array(ks, dtype=np.int64)}
    for j, name in enumerate(names):
        out[name] = np.array([d[k][j] for k in ks], dtype=float)
    return out


def start_messages(scn, spec) -> tuple:
    """(mission, graphs) of load_bag for the messages the mission node publishes at the start of a
    run of scenario ``scn``: its Mission (revision 1, stamped 0; ``spec``, the MissionSpec it
    broadcasts, with the run's overrides) through cpf_core.ros.convert, read
    as the bag reader reads it, and its CommGraph (revision 1, stamped 0; a preset keeps its name)."""
    from cpf_core.ros.convert import graph_to_msg, mission_to_msg     # cpf_msgs: the messages themselves
    mission = bag_read.mission_dict(mission_to_msg(spec, revision=1))
    graph = graph_from_spec(scn.graph, scn.ids)
    if isinstance(scn.graph, str) and scn.graph.lower() in ('complete', 'line', 'ring', 'star'):
        graph.name = scn.graph.lower()                             # as mission_node
    g = graph_to_msg(graph, revision=1)
    graphs = [{'t': 0.0, 'revision': 1, 'name': g.name, 'ids': [int(i) for i in g.ids],
               'edges': [(int(a), int(b)) for a, b in zip(g.edges_from, g.edges_to)],
               'algebraic_connectivity': float(g.algebraic_connectivity), 't_recv': 0.0}]
    return mission, graphs
