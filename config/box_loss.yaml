# Issue 32's loss row: config/box.yaml's four UAVs and 2 kg box, and UAV 2's hook released at 20 s,
# in the cruise. The three survivors keep their attachment points and fly the level formation of
# three (cpf_core.level_formation: the even share, the wires turned to carry the box's moment),
# moving there over formation.transition_time (docs/rigid_load.md, "A loss").
name: box_loss
uavs:
  count: 4
load:
  kind: rigid
  mass: 2.0                 # [kg]
  sides: [0.8, 0.6, 0.3]    # [m]
  attach: top_corners
faults:
  - {uav: 2, at: 20.0, kind: release}
load_control:                        # the tilt law on a rigid load: the swing damper b = pair_kp e on each
  law: tilt                          # wire's attachment point (docs/rigid_load.md, "Damping the swing")
