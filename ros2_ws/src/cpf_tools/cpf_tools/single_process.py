"""The closed loop of ``scripts/launch.sh`` (lockstep) in ONE process, no ROS: the sim engine and N agent
runtimes wired by direct calls; it gives the same states, byte for byte (tests/test_targets_*.py hold it to bag
digests). A gamma reaches every listener of its sender at once (a new one gets the sender's newest GAMMA_SUB_DEPTH,
as transient_local does); each agent's link model decides when it may use it. Timing: cpf_tools.measured_loop."""
from cpf_agent.agent_mission import agent_mission_from_spec
from cpf_agent.params import defaults as agent_defaults
from cpf_agent.runtime import INFO, AgentRuntime
from cpf_core import cdr
from cpf_core.comm import GAMMA_SUB_DEPTH
from cpf_core.graph import graph_from_spec
from cpf_core.mission import broadcast_mission
from cpf_core.scenario import load_scenario
from cpf_sim.engine import SimEngine
from cpf_sim.protocol import RunSettings


class LoopError(RuntimeError):
    """The protocol did what a lockstep cannot (a rejected command, an answer to a gamma)."""


class ClosedLoop:
    """``comm``: launch.sh's --comm-* over the scenario's comm: (``outages``: --comm-outage's text);
    ``duration`` [s sim] (None: the scenario's); ``faults``: Fault tuple instead of the scenario's;
    ``law``: launch.sh's --law over the scenario's load_control.law (None: the scenario's)."""

    def __init__(self, n=None, scenario=None, comm=None, duration=None, faults=None, law=None):
        self.scn = scn = load_scenario(scenario, uav_count=n)
        self.sim = SimEngine(scn, faults=faults)
        self.sim.configure(RunSettings(scn.duration if duration is None else float(duration), scn.lockstep_timeout,
                                       scn.startup_timeout, 0.0))
        self.n, self.dt, self.end_step = self.sim.n, self.sim.dt, self.sim.proto.end_step
        comm = dict(comm or {})
        self.spec = broadcast_mission(scn, comm, comm.pop('outages', ''), law=law or '')   # what /cpf/mission carries
        graph = graph_from_spec(scn.graph, scn.ids)
        self.agents = [AgentRuntime(int(i), **agent_defaults()) for i in self.spec.ids]
        self.broadcasts, self.statuses = {a.uid: {} for a in self.agents}, {a.uid: [] for a in self.agents}
        self._raw = (None, b'')                   # (the state, its bytes): made once a step
        for a in self.agents:
            self._carry(a, a.on_mission(scn.name, 0, lambda w, i=a.uid: agent_mission_from_spec(self.spec, i, w)))
            self._carry(a, a.on_graph(scn.name, 0, lambda: graph))

    state, info, gate, faults = (property(lambda s, k=k: getattr(s.sim, k)) for k in ('state', 'info', 'gate', 'faults'))

    def state_bytes(self) -> bytes:
        """The current state's SystemState bytes, made once: a recorder and every agent get one object."""
        self._raw = self._raw if self._raw[0] is self.sim.state else (self.sim.state, self.sim.state_bytes())
        return self._raw[1]

    def _carry(self, a: AgentRuntime, out, quiet=False) -> None:
        """What agent a sent: its commands to the sim, its gamma to those who listen to it."""
        if quiet and (out.cmd or [line for line in out.logs if line[0] != INFO]):
            raise LoopError(f'UAV {a.uid} answered a gamma or refused one: {out.logs}')
        self.statuses[a.uid] += out.status         # what /uav<i>/status carries (AgentRuntime._status)
        for j in out.listen:                      # a new neighbour (a re-plan): its newest broadcasts, which
            for tag in sorted(self.broadcasts[j])[-GAMMA_SUB_DEPTH:]:      # may complete a state waiting for it
                self._carry(a, a.on_gamma(j, self.broadcasts[j][tag][3]))
        for raw in out.cmd:
            o = self.sim.offer_command(raw, a.uid)
            if not o.accepted:
                raise LoopError(f'the sim rejected the command of UAV {a.uid} for step {o.step}: {o.reason}')
        for raw in out.gamma:
            _, (sec, nsec, _, tag, g, gd, *_load) = cdr.PATH_PARAMETER_CODEC.decode(raw)
            self.broadcasts[a.uid].setdefault(tag, (sec * 10 ** 9 + nsec, g, gd, raw))
            for b in [b for b in self.agents if a.uid in b.proto.neighbors]:
                self._carry(b, b.on_gamma(a.uid, raw), quiet=True)
        if out.timer:                             # a gamma that will never come (all that exist have): the timeout
            self._carry(a, a.on_timeout(out.timer, 0.0))

    def answer_all(self) -> None:
        """Every agent answers the current state, as its node would."""
        for a in self.agents:
            self._carry(a, a.on_state(self.state_bytes()))

    def step(self) -> None:
        """One lockstep step k -> k + 1: every agent answers the state of step k, then the physics."""
        self.answer_all()
        r = self.sim.advance()
        if not r.ok or r.diverged:
            raise LoopError(f'step {self.sim.state.step}: {r.error or "the physics diverged"}')

    finish = answer_all       # the agents answer the run's last state (hover, a last broadcast), as the nodes do
