"""The ``/cpf/mission`` node: broadcasts the mission and the communication graph, swaps the graph.

Parameters: the table PARAMETERS below, rendered in cpf_mission/README.md.

Publishes /cpf/mission (cpf_msgs/Mission) and /cpf/comm_graph (cpf_msgs/CommGraph), both
reliable + transient_local with depth 1, so that a late or restarted agent gets both at once.
Serves /cpf/set_comm_graph (cpf_msgs/srv/SetCommGraph): a valid graph is republished (revision
+1) and the swap is logged with the old and new lambda_2; an invalid one is answered with the
reason and the graph in force stays as it was.

An invalid scenario ends the process with exit code 2 and the reason on stderr.
"""

from __future__ import annotations

import os
import sys

from rclpy.node import Node

from cpf_msgs.msg import CommGraph as CommGraphMsg
from cpf_msgs.msg import Mission
from cpf_msgs.srv import SetCommGraph

from cpf_core.comm import PARAMETERS as COMM_PARAMETERS, CommError
from cpf_core.graph import CommGraph, GraphError, graph_from_spec
from cpf_core.load_control import LoadControlError
from cpf_core.mission import broadcast_mission
from cpf_core.params import Param, ParameterError, ParamTable
from cpf_core.ros.convert import graph_to_msg, mission_to_msg
from cpf_core.ros.params import NodeParameters
from cpf_core.ros.qos import LATCHED_QOS
from cpf_core.scenario import MAX_UAVS, ScenarioError, load_scenario
from cpf_core.ros.spin import run_node


# The node's parameters, once: descriptors, validation and cpf_mission/README.md's table come
# from here. All read-only: restart the node to change them (swap the graph with /cpf/set_comm_graph).
PARAMETERS = ParamTable(
    Param('scenario', str, '', 'scenario YAML file; empty: the built-in paper scenario (`config/paper.yaml`)',
          read_only=True),
    Param('uav_count', int, 0, 'rescale the scenario to this many UAVs (symmetric formation); 0: as in the file',
          range=(0, MAX_UAVS), unit='UAVs', read_only=True),
    Param('graph', str, '', 'initial graph: `complete`, `line`, `ring`, `star` or a YAML file `{ids, edges}`; '
          "empty: the scenario's. Swap it at runtime with `/cpf/set_comm_graph`", read_only=True),
    *(Param(f'comm_{key}', float, -1.0, f"{what}; sent in the mission to every agent; -1: the scenario's "
            f"`comm:`", range=(-1.0, hi), unit=unit, read_only=True) for key, unit, hi, what in COMM_PARAMETERS),
    Param('law', str, '', "the agents' law, over the scenario's `load_control.law`: `paper` or `tilt` "
          "(docs/load_control.md); empty: the scenario's", read_only=True),
    Param('comm_outages', str, '', 'links down: comma-separated `UAV:START:END` (every link of that UAV) or '
          '`FROM>TO:START:END` (one directed link), for the broadcasts tagged in [START, END) s of sim time; '
          "`none`: no outage; empty: the scenario's `comm.outages`", read_only=True),
)


def resolve_graph_request(req, ids) -> CommGraph:
    """The graph a SetCommGraph request asks for (raises GraphError with the reason)."""
    preset = (req.preset or '').strip()
    text = req.yaml or ''
    has_edges = len(req.edges_from) > 0 or len(req.edges_to) > 0
    given = [name for name, ok in (('preset', bool(preset)), ('yaml', bool(text.strip())),
                                   ('edges', has_edges)) if ok]
    if not given:
        raise GraphError('empty request: give a preset, a YAML graph, or edges_from/edges_to')
    if len(given) > 1:
        raise GraphError(f'give only one of preset, yaml, edges (got {", ".join(given)})')
    if preset:
        return graph_from_spec(preset, ids, allow_files=False)
    if text.strip():
        return graph_from_spec(text, ids, name='yaml', allow_files=False)
    if len(req.edges_from) != len(req.edges_to):
        raise GraphError(f'edges_from and edges_to differ in length '
                         f'({len(req.edges_from)} vs {len(req.edges_to)})')
    return CommGraph(list(ids), list(zip(req.edges_from, req.edges_to)), name='edges')


class MissionNode(Node):
    def __init__(self, **kwargs):
        super().__init__('mission', namespace='/cpf', **kwargs)
        self.par = par = NodeParameters(self, PARAMETERS)
        path, count, graph_override = par['scenario'], par['uav_count'], par['graph'].strip()
        # raises ScenarioError: main() reports it and exits non-zero
        self.scenario = load_scenario(path or None, uav_count=count or None)
        scn = self.scenario
        spec = graph_override or scn.graph
        self.graph = graph_from_spec(spec, scn.ids)
        if isinstance(spec, str) and spec.lower() in ('complete', 'line', 'ring', 'star'):
            self.graph.name = spec.lower()
        self.graph_revision = 1
        self.rejected_requests = 0   # /cpf/set_comm_graph requests rejected
        self.mission_revision = 1
        self._mission_pub = self.create_publisher(Mission, 'mission', LATCHED_QOS)
        self._graph_pub = self.create_publisher(CommGraphMsg, 'comm_graph', LATCHED_QOS)
        self._srv = self.create_service(SetCommGraph, 'set_comm_graph', self._on_set_graph)
        self.mission = broadcast_mission(scn, {key: par[f'comm_{key}'] for key, *_ in COMM_PARAMETERS},
                                         par['comm_outages'], self.mission_revision,
                                         law=par['law'])    # CommError, LoadControlError: exit 2
        comm = self.mission.comm
        self._mission_msg = mission_to_msg(self.mission, revision=self.mission_revision)
        # the mission and the first graph hold from the start of the run: stamped t = 0 (the node
        # takes no /clock; docs/interfaces.md), so that two lockstep runs record the same messages
        self._mission_pub.publish(self._mission_msg)
        self._graph_msg = self._make_graph_msg(initial=True)
        self._graph_pub.publish(self._graph_msg)
        self.get_logger().info(
            f'mission {scn.name!r}: {scn.n} UAVs, {scn.path["kind"]} path, gamma_end '
            f'{scn.gamma_end:.3f} m, tilt {"on" if scn.tilt else "off"}; graph {self._describe(self.graph)}'
            f'; gamma broadcast threshold {comm.threshold:g} m, heartbeat {comm.heartbeat:g} s, repeat '
            f'{comm.repeat} x {comm.repeat_interval:g} s; delay {comm.delay:g} s + jitter {comm.jitter:g} s, '
            f'loss {comm.loss:g} (bursts {comm.burst:g} s), seed {comm.seed}, {len(comm.links)} own links, '
            f'{len(comm.outages)} outages'
            f' (scenario {scn.source or "built-in"})')

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _describe(g: CommGraph) -> str:
        edges = ', '.join(f'{a}-{b}' for a, b in g.edges)
        return f'{g.name or "custom"!r} [{edges}] lambda_2 = {g.algebraic_connectivity:.4f}'

    def _make_graph_msg(self, initial: bool = False) -> CommGraphMsg:
        """The graph in force as a message; a swapped one is stamped with the node's ROS time
        (wall clock, or sim time when started with use_sim_time)."""
        return graph_to_msg(self.graph, revision=self.graph_revision,
                            stamp=None if initial else self.get_clock().now().to_msg())

    # ------------------------------------------------------------------ service
    def _on_set_graph(self, req, resp):
        try:
            new = resolve_graph_request(req, self.scenario.ids)
        except GraphError as e:
            self.rejected_requests += 1
            resp.accepted = False
            resp.reason = str(e)
            resp.graph = self._graph_msg
            resp.rejected_requests = min(self.rejected_requests, 2 ** 32 - 1)
            self.get_logger().warning(f'rejected graph swap: {e}; keeping {self._describe(self.graph)} '
                                      f'({self.rejected_requests} rejected so far)')
            return resp
        old = self.graph
        self.graph = new
        self.graph_revision += 1
        self._graph_msg = self._make_graph_msg()
        self._graph_pub.publish(self._graph_msg)
        self.get_logger().info(
            f'comm graph swapped (revision {self.graph_revision}): {self._describe(old)} -> '
            f'{self._describe(new)}')
        resp.accepted = True
        resp.reason = 'accepted'
        resp.graph = self._graph_msg
        resp.rejected_requests = min(self.rejected_requests, 2 ** 32 - 1)
        return resp


def main(args=None):
    # CPF_MISSION_EXECUTOR=single selects the SingleThreadedExecutor (docs/architecture.md, "Executors")
    return run_node(MissionNode, 'mission', {(ScenarioError, GraphError, CommError, LoadControlError): 'invalid scenario',
                                                ParameterError: 'invalid parameter'}, args=args,
                    executor='single' if os.environ.get('CPF_MISSION_EXECUTOR', '') == 'single' else 'events')

if __name__ == '__main__':
    sys.exit(main())
