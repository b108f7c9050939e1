# Issue 32's third row: a ring of six UAVs carries a 3 kg bar, 2 m long, on three wires at each end,
# along the paper's circle at 3 m/s (docs/rigid_load.md). At each end one wire leans out along the
# bar and two across it, so that no two UAVs come closer than 2.1 m; the even share of the six
# makes no moment about the centre (the two ends mirror each other).
name: bar
uavs:
  count: 6
graph: ring
load:
  kind: rigid
  mass: 3.0                          # [kg]
  sides: [2.0, 0.05, 0.05]           # [m]; inertia: the solid bar's
  heading: path                      # held level, across the track: all its wires are attached on one line, which
  heading_angle_deg: 90.0            # cannot make a moment about the bar's axis, so the path's centripetal
                                     # force must lie along it (docs/rigid_load.md, "Holding the load level")
  attach:                            # [m] three at each end, on its top
    - [1.0, 0.0, -0.025]
    - [1.0, 0.0, -0.025]
    - [1.0, 0.0, -0.025]
    - [-1.0, 0.0, -0.025]
    - [-1.0, 0.0, -0.025]
    - [-1.0, 0.0, -0.025]
formation:
  l_deg: [0.0, 90.0, 270.0, 180.0, 90.0, 270.0]
load_control:                        # the tilt law on a rigid load: the swing damper b = pair_kp e on each
  law: tilt                          # wire's attachment point (docs/rigid_load.md, "Damping the swing")
