"""Issue 32's first three rows in the single-process loop, with the paper's law along the paper's
circle at 3 m/s (docs/rigid_load.md, "A box in flight"): four UAVs carry the 2 kg box (0.8 x 0.6 x
0.3 m, wires at its top corners, config/box.yaml), three a triangular plate (config/plate.yaml),
and a ring of six a 2 m bar on three wires at each end (config/bar.yaml).

Measured over the cruise (gamma in the profile's middle phase): the load's error against p_L of
the agents' mean gamma, its attitude against the formation's load frame R_l^n(gamma), and the
wires' tension spread; no wire slack and the wires' residual at every step. The box turns with
the formation's frame, which tilts by the load's acceleration (eq. 52): the test also checks that
its tilt from level is that of the frame, which is why the issue's "held level, < 2 deg" is not met
yet (issue 32, item 3: a law that holds the box level)."""
import math
import os

import numpy as np
import pytest

from cpf_core.formation import formation_paths
from cpf_sim.rigid import quat_to_matrix
from cpf_tools.single_process import ClosedLoop

CONFIG = os.path.join(os.path.dirname(__file__), '..', 'config')
EVERY = 5                   # [steps] sampled
# the bounds: load position error RMS [m], attitude error RMS [deg], cruise tension spread max (None: none)
ROWS = {'box': (0.02, 2.0, 0.05), 'plate': (0.02, 2.0, None), 'bar': (0.03, 3.0, None)}


def _angle(Ra, Rb) -> float:
    """[deg] the rotation between two attitudes."""
    return math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(Ra.T @ Rb) - 1.0) / 2.0))))


@pytest.mark.parametrize('name', sorted(ROWS))
def test_the_team_carries_the_rigid_load_around_the_papers_circle(name):
    max_err, max_att, max_spread = ROWS[name]
    cl = ClosedLoop(scenario=os.path.join(CONFIG, f'{name}.yaml'))
    fps = formation_paths(cl.scn)
    frame = fps[0].frame
    cruise = cl.scn.profile[1][:2]                       # (gamma_start, gamma_end) of the cruise at 3 m/s
    rows, worst_res = [], 0.0
    for k in range(cl.end_step):
        cl.step()
        st, info = cl.sim.state, cl.sim.info
        worst_res = max(worst_res, info.max_residual)
        if k % EVERY:
            continue
        g = float(np.mean([a.gamma for a in cl.agents]))
        if not cruise[0] <= g <= cruise[1]:
            continue
        R = quat_to_matrix(st.ql)
        psi = frame.angles(g)[0]
        level = np.array([[math.cos(psi), -math.sin(psi), 0.0], [math.sin(psi), math.cos(psi), 0.0], [0.0, 0.0, 1.0]])
        T = info.tension
        rows.append((np.linalg.norm(st.pl - fps[0].load_position(g)), _angle(frame.matrix(g), R), _angle(level, R),
                     _angle(level, frame.matrix(g)), (T.max() - T.min()) / T.mean()))
    cl.finish()
    err, att, tilt, frame_tilt, spread = np.array(rows).T
    print(f'{name}, cruise ({len(rows)} samples): load error RMS {100 * np.sqrt(np.mean(err ** 2)):.2f} cm, max '
          f'{100 * err.max():.2f} cm; attitude against the load frame RMS {np.sqrt(np.mean(att ** 2)):.2f} deg, max '
          f'{att.max():.2f} deg; tilt from level {tilt.mean():.2f} deg (the frame\'s {frame_tilt.mean():.2f} deg); '
          f'tension spread mean {100 * spread.mean():.2f} %, max {100 * spread.max():.2f} %; residual <= {worst_res:.1e} m; '
          f'slack transitions {cl.sim.state.slack_transitions}')
    assert len(rows) > 100
    assert np.sqrt(np.mean(err ** 2)) < max_err              # the row
    if max_spread is not None:
        assert spread.max() < max_spread                     # ... cruise tension spread
    assert cl.sim.state.slack_transitions == 0               # ... no slack
    assert np.sqrt(np.mean(att ** 2)) < max_att              # the load follows the formation's frame
    assert np.mean(np.abs(tilt - frame_tilt)) < 0.5          # ... and tilts with it, not level
    assert worst_res < 1e-6
    assert cl.sim.finished and np.mean([a.gamma for a in cl.agents]) > cl.scn.profile[-1][1] - 5.0
