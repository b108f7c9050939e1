"""Latency compensation: what an agent predicts of its own UAV over its state-to-command latency.

A command that answers state k acts from step k + d (``UavState.command_latency``; the
scenario's ``uavs.latency_steps``, cpf_sim.commands). Computed from state k as it stands, it is
d steps late where it acts. The law then closes a loop through a delay, and the fast part of
that loop is the agent's own path parameter: gamma_ddot (44) takes h3, which holds the velocity
error z2 with the gain m K_p, and gamma moves the reference that the force tracks. With the
paper's gains this loop is faster than 1 / (30 ms), and on a ring of 12 UAVs, whose wires each
hold a twelfth of the load, 3 steps of latency made the wires chatter for the whole mission
(docs/latency.md).

The agent knows the commands it has sent and that have not acted yet: those for the states
k - d .. k - 1, which act over the steps k .. k + d - 1. ``SelfPredictor`` integrates its
UAV's translational model (the plant of the law, cpf_agent.controller):

    M v' = F + tau_L - D v + m g e3,     p' = v

over those d steps from the measured (p, v), with F the commands in order and tau_L the measured
cable force held, and the agent evaluates the law at the predicted state, with its gamma carried
over the same d steps at its rate (gamma + gamma_dot d dt). This is a Smith predictor on the
vehicle's own motion: it takes the latency out of the loop as far as the model holds (the
attitude loop's lag and the cable force's change over d steps are what it leaves; they set the
margin, docs/latency.md).

Pure Python; every quantity on the step grid, so two lockstep runs compute the same floats.
"""
from __future__ import annotations

from collections import deque


class SelfPredictor:
    """The commands this UAV has sent, by the state they answered, and its predicted state.

    mass [kg], drag (3,) [N s/m] and gravity [m/s^2] of the law's model."""

    def __init__(self, mass: float, drag, gravity: float):
        self.mass = float(mass)
        self.drag = tuple(float(x) for x in drag)
        self.gravity = float(gravity)
        self._sent = deque()          # (step, (fx, fy, fz)) of the commands sent, oldest first

    def record(self, step: int, force) -> None:
        """The command sent for state ``step`` [N, ned] (after every answer)."""
        self._sent.append((int(step), tuple(float(x) for x in force)))

    def pending(self, step: int, latency: int) -> list:
        """The forces that act over the steps ``step`` .. ``step`` + latency - 1: the commands sent
        for the states step - latency .. step - 1, in order; a state without a command (a skipped
        one) holds the one before it, as the sim does (cpf_sim.commands). Drops what can no longer
        act."""
        k, d = int(step), int(latency)
        sent = self._sent
        while len(sent) > 1 and sent[1][0] <= k - d:
            sent.popleft()            # keep the newest command at or before k - d: it holds
        out, held, j = [], None, 0
        items = list(sent)
        for s in range(k - d, k):
            while j < len(items) and items[j][0] <= s:
                held = items[j][1]
                j += 1
            out.append(held)
        return out

    def predict(self, p, v, tau_L, dt: float, forces) -> tuple:
        """(p, v) after len(forces) steps of dt [s] from (p [m], v [m/s], ned) under the forces
        [N, ned] in order (None: a step whose command is not known, the first ones of a run:
        the UAV is taken to hold its hover, F = -m g e3 - tau_L), with the cable force tau_L [N]
        held. Exact for a constant force per step to O(dt^3) (midpoint rule)."""
        m, g = self.mass, self.gravity
        dx, dy, dz = self.drag
        px, py, pz = (float(x) for x in p)
        vx, vy, vz = (float(x) for x in v)
        tx, ty, tz = (float(x) for x in tau_L)
        for f in forces:
            if f is None:
                fx, fy, fz = -tx, -ty, -m * g - tz
            else:
                fx, fy, fz = f
            ax, ay, az = (fx + tx - dx * vx) / m, (fy + ty - dy * vy) / m, (fz + tz + m * g - dz * vz) / m
            # midpoint: the drag at the half step
            hx, hy, hz = vx + 0.5 * dt * ax, vy + 0.5 * dt * ay, vz + 0.5 * dt * az
            ax, ay, az = (fx + tx - dx * hx) / m, (fy + ty - dy * hy) / m, (fz + tz + m * g - dz * hz) / m
            px, py, pz = px + dt * hx, py + dt * hy, pz + dt * hz
            vx, vy, vz = vx + dt * ax, vy + dt * ay, vz + dt * az
        return (px, py, pz), (vx, vy, vz)
