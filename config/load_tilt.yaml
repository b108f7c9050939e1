# The paper's Sec. VIII mission with a steady push of 0.5 N on the load, sideways (east), through the
# whole mission, flown by the load-aware tilt law (load_control: law tilt; docs/load_control.md):
# each UAV measures the load through its own wire and the formation leans to carry the push with
# equal tensions. With law: paper the load leans 4.7 cm off its path with a 20 % tension spread.
# This file is merged over paper.yaml key by key (docs/scenarios.md). Units SI, world frame NED.
name: paper_sec8_load_tilt

load_control:
  law: tilt

disturbance:
  pushes:
    - target: load
      shape: constant
      amplitude: 0.5        # [N]
      direction: [0.0, 1.0, 0.0]   # [ned] east
      start: 0.0            # [s]
      duration: 45.0        # [s] the whole mission
