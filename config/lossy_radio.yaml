# A variant of config/paper.yaml for a lossy, delayed radio link (README "Communication"): the same
# mission with the coordination gains K1 = 2, K2 = 10 and gamma on every step over links of 0.1 s
# delay and 30 % loss. Run: scripts/launch.sh --config config/lossy_radio.yaml
# This file is merged over paper.yaml key by key (README "Scenario files"): it names only what
# differs, everything else (team, load, path, profile, kp ... k_eta, heartbeat, seed, sim) is the
# paper's.
name: lossy_radio            # the paper's scenario over a radio link: 0.1 s delay, 30 % loss

gains:                      # the paper's, but K1 = 2, K2 = 10 (README "Communication"): with the
                            # paper's K1 = K2 = 30 the consensus loses stability beyond ~0.05 s of delay
  k1: 2.0
  k2: 10.0

comm:                       # how gamma crosses the network (cpf_core.comm; README "Communication")
  threshold: 0.0            # [m] every step: with 30 % loss an event-triggered broadcast that is lost
                            # leaves the receivers on an old estimate until the next heartbeat
  delay: 0.1                # [s] sim time from a broadcast to its use (per link: links: [...])
  loss: 0.3                 # [0..1] probability that a broadcast is lost on a link (deterministic)
