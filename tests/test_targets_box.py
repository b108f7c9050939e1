"""Issue 32's first three rows in the single-process loop, along the paper's circle at 3 m/s, with
the scenarios' law, the tilt law, which flies a rigid load as the swing damper (docs/rigid_load.md,
"Damping the swing"): four UAVs carry the 2 kg box (0.8 x 0.6 x 0.3 m, wires at its top corners,
config/box.yaml), three a triangular plate (config/plate.yaml), and a ring of six a 2 m bar on
three wires at each end, held across the track (config/bar.yaml); the box again with its heading
fixed, pointing north all the way round (load.heading: fixed); and the plate with the paper's law,
which leaves the rocking of its start in the cruise (2.03 cm: over the issue's 2 cm).

Measured over the cruise (gamma in the profile's middle phase): the load's error against p_L of
the agents' mean gamma, its attitude against the desired one, level with its heading R_d(gamma)
(cpf_core.level_formation), its tilt from level, and the wires' tension spread; no wire slack and
the wires' residual at every step. Without the level formation the box turned with the point
mass's load frame, 5.2 deg from level in this cruise; the test checks that the frame still tilts
that much, so a level load is the formation's doing."""
import math
import os

import numpy as np
import pytest
import yaml

from cpf_core.formation import formation_paths
from cpf_sim.rigid import quat_to_matrix
from cpf_tools.single_process import ClosedLoop

CONFIG = os.path.join(os.path.dirname(__file__), '..', 'config')
EVERY = 5                   # [steps] sampled
# the bounds: load position error RMS [m], attitude error RMS [deg], cruise tension spread max (None: none)
ROWS = {'box': (0.02, 2.0, 0.05), 'plate': (0.02, 2.0, None), 'bar': (0.03, 3.0, None),
        'box_fixed': (0.02, 2.0, 0.05),     # the box held pointing north all the way round (load.heading: fixed)
        'plate_paper': (0.025, 2.0, None)}  # the plate with the paper's law: 2.03 cm, over the 2 cm
# measured with the damper (docs/rigid_load.md): the load's error RMS [m] at most this
DAMPED = {'box': 0.002, 'plate': 0.002, 'bar': 0.002, 'box_fixed': 0.002}


def _angle(Ra, Rb) -> float:
    """[deg] the rotation between two attitudes."""
    return math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(Ra.T @ Rb) - 1.0) / 2.0))))


@pytest.mark.parametrize('name', sorted(ROWS))
def test_the_team_carries_the_rigid_load_around_the_papers_circle(name, tmp_path):
    max_err, max_att, max_spread = ROWS[name]
    scenario = os.path.join(CONFIG, f'{name.replace("_paper", "")}.yaml')
    if name == 'box_fixed':
        with open(os.path.join(CONFIG, 'box.yaml')) as f:
            doc = yaml.safe_load(f)
        doc['load'].update(heading='fixed', heading_angle_deg=0.0)
        scenario = tmp_path / 'box_fixed.yaml'
        scenario.write_text(yaml.safe_dump(doc))
    cl = ClosedLoop(scenario=str(scenario), law='paper' if name.endswith('_paper') else None)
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
        T = info.tension
        rows.append((np.linalg.norm(st.pl - fps[0].load_position(g)), _angle(fps[0].load_attitude(g), R),
                     math.degrees(math.acos(min(1.0, R[2, 2]))), _angle(_rz(frame.angles(g)[0]), frame.matrix(g)),
                     (T.max() - T.min()) / T.mean()))
    cl.finish()
    err, att, tilt, frame_tilt, spread = np.array(rows).T
    print(f'{name}, cruise ({len(rows)} samples): load error RMS {100 * np.sqrt(np.mean(err ** 2)):.2f} cm, max '
          f'{100 * err.max():.2f} cm; attitude against level with its heading RMS {np.sqrt(np.mean(att ** 2)):.2f} deg, '
          f'max {att.max():.2f} deg; tilt RMS {np.sqrt(np.mean(tilt ** 2)):.2f} deg (the point mass\'s frame: '
          f'{frame_tilt.mean():.2f} deg); tension spread mean {100 * spread.mean():.2f} %, max {100 * spread.max():.2f} %; '
          f'residual <= {worst_res:.1e} m; slack transitions {cl.sim.state.slack_transitions}')
    assert len(rows) > 100
    assert np.sqrt(np.mean(err ** 2)) < max_err              # the row
    if name in DAMPED:
        assert cl.spec.load_control.tilt and np.sqrt(np.mean(err ** 2)) < DAMPED[name]     # ... the damper's
    else:
        assert not cl.spec.load_control.tilt and np.sqrt(np.mean(err ** 2)) > 0.015        # without: 2.03 cm
    assert np.sqrt(np.mean(att ** 2)) < max_att              # ... held level, with its heading
    assert np.sqrt(np.mean(tilt ** 2)) < max_att
    if max_spread is not None:
        assert spread.max() < max_spread                     # ... cruise tension spread
    assert cl.sim.state.slack_transitions == 0               # ... no slack
    assert frame_tilt.min() > 4.5                            # the point mass's frame would have tilted it
    assert worst_res < 1e-6
    assert cl.sim.finished and np.mean([a.gamma for a in cl.agents]) > cl.scn.profile[-1][1] - 5.0


def _rz(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_the_box_survives_the_loss_of_a_corner():
    """Issue 32's loss row (config/box_loss.yaml): UAV 2's hook released at 20 s, in the cruise; the
    three survivors keep their attachment points and move to the level formation of three over
    formation.transition_time (cpf_core.level_formation's even share; docs/rigid_load.md, "A
    loss"), the damper restarted on it. Against the load path at the survivors' mean gamma and
    level with its heading. With the paper's law the error 10 s after was 0.052 m."""
    cl = ClosedLoop(scenario=os.path.join(CONFIG, 'box_loss.yaml'))
    fps = formation_paths(cl.scn)
    rows = []
    for k in range(cl.end_step):
        cl.step()
        st = cl.sim.state
        if k % EVERY:
            continue
        g = float(np.mean([a.gamma for a, gone in zip(cl.agents, st.released) if not gone]))
        R = quat_to_matrix(st.ql)
        rows.append(((k + 1) * 0.01, np.linalg.norm(st.pl - fps[0].load_position(g)),
                     _angle(fps[0].load_attitude(g), R)))
    cl.finish()
    t, err, att = np.array(rows).T
    after, late = t >= 20.0, t >= 30.0
    print(f'box_loss: peak {err[after].max():.3f} m after the loss; from 30 s: error max {err[late].max():.3f} m, '
          f'attitude max {att[late].max():.2f} deg; slack transitions {cl.sim.state.slack_transitions}')
    assert cl.sim.state.released.tolist() == [False, True, False, False]
    laws = [a.core.load_law for a, gone in zip(cl.agents, cl.sim.state.released) if not gone]
    assert all(law.pair and not law.handed_over for law in laws)      # the damper restarted on the survivors'
    assert err[after].max() < 0.5                        # the peak
    assert err[late].max() < 0.05                        # the 10 s after (measured 0.011 m)
    assert att[late].max() < 5.0                         # the attitude from 10 s after
    assert cl.sim.state.slack_transitions == 0
    survivors = [a.gamma for a, gone in zip(cl.agents, cl.sim.state.released) if not gone]
    assert cl.sim.finished and np.mean(survivors) > cl.scn.profile[-1][1] - 5.0     # completes with 3
