# The paper's Sec. VIII mission (config/paper.yaml) in a fresh breeze: the air of docs/wind.md.
# A mean wind of 5 m/s from the west (blowing east, across the circle), 1/7 power-law shear,
# Dryden turbulence of sigma 1.5 m/s (MIL-F-8785C low altitude, frozen in the mean wind), and a
# 1 - cos gust of 4 m/s for 2 s in cruise. Every body meets the drag 1/2 rho C_dA |w - v| (w - v)
# of the air at it (uavs.drag_area, load.drag_area in paper.yaml); the controller knows none of it
# and keeps the paper's D v. Seeded: every run of this file meets the same air.
#   scripts/launch.sh --config config/wind.yaml --record /tmp/wind_bag && scripts/plot.sh /tmp/wind_bag
# This file is merged over paper.yaml key by key (docs/scenarios.md): it names only what differs.
# Units are SI. World frame NED (z down).
name: paper_sec8_wind

wind:
  mean:
    speed: 5.0              # [m/s] at the reference height
    direction: [0.0, 1.0, 0.0]   # [ned] where the air goes: east (a wind from the west)
    height: 10.0            # [m] reference height: the path's (path.center z = -10 m)
    shear: power            # U(h) = U (h / height)^exponent
    exponent: 0.142857      # 1/7: open, level terrain, neutral air
  turbulence:
    seed: 1                 # the same air in every run
    sigma: 1.5              # [m/s] every component's intensity; scale lengths from the height
    height: 10.0            # [m] for the scale lengths (L_u = L_v = 67 m, L_w = 10 m here)
  gusts:
    - amplitude: 4.0        # [m/s] peak of the 1 - cos gust, at the reference point (the origin)
      direction: [0.0, 1.0, 0.0]   # [ned] with the mean wind
      start: 20.0           # [s] in cruise (3 m/s from t ~ 18 s to t ~ 25 s)
      duration: 2.0         # [s]
