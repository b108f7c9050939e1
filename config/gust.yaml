# The paper's Sec. VIII scenario (config/paper.yaml) with a push on the load during cruise:
# a 1 - cos push of 2 N peak, sideways (east), from t = 19 s for 2 s (cpf_tools.gust plots it).
# A push is a force stated in newtons, not air (a gust of wind is the wind: section, in m/s,
# config/wind.yaml). The controller does not know it.
# This file is merged over paper.yaml key by key (docs/scenarios.md): it names only what
# differs, everything else (team, load, path, profile, gains, comm, sim) is the paper's.
# Units are SI. World frame NED (z down).
name: paper_sec8_gust
duration: 28.0              # [s] covers the gust and 7 s of recovery

disturbance:
  pushes:
    - target: load          # load | uavs | all | [ids]
      shape: one_minus_cos  # one_minus_cos | constant
      amplitude: 2.0        # [N] peak of the 1 - cos push
      direction: [0.0, 1.0, 0.0]   # [ned] east
      start: 19.0           # [s] in cruise (3 m/s from t ~ 18 s to t ~ 25 s)
      duration: 2.0         # [s]
