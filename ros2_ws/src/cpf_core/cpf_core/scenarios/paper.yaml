# The paper's Sec. VIII scenario (Klausen et al.): 3 multirotors of 4 kg carry a 1 kg load
# around a circle of radius 10 m, accelerating from 0.5 m/s to 3 m/s over the first third.
# Units are SI, angles in degrees only where the key ends in _deg. World frame NED (z down).
# This file is the base of every scenario: it lists every key with the paper's value, and a user's
# file is merged over it key by key (cpf_core.scenario; docs/scenarios.md).
name: paper_sec8
duration: 45.0              # [s] simulated time of the mission

uavs:
  count: 3
  mass: 4.0                 # [kg] (scalar: same for all, or a list of N)
  inertia: [0.08, 0.08, 0.14]   # diagonal [kg m^2], body FRD
  drag: [0.3, 0.3, 0.3]     # diagonal of D [N s/m]; known to the controller, as in the paper; the sim's
                            # plant drag in calm air (no wind: section)
  drag_area: 0.163          # [m^2] C_d A per world axis (a number or 3): the quadratic drag in air (wind:),
                            # in place of D v; 2 D / (rho 3 m/s), the paper's D at its cruise speed (docs/wind.md)
  max_tilt_deg: 30.0        # roll/pitch limit of the low-level controller
  max_thrust: 120.0         # [N] commands above this are saturated
  max_yaw_rate_deg: 180.0   # [deg/s] commanded yaw rates are clipped to this (the paper gives none)
  latency_steps: 0          # [physics steps] from a state to its command acting (estimation, compute, link
                            # to the autopilot; scalar or a list of N): the command for state k acts from
                            # step k + latency_steps (docs/latency.md). The paper has none.
  failsafe_timeout: 0.5     # [s sim] a vehicle whose command has been held (stale) this long releases its
                            # hook, as a vehicle's failsafe would (docs/faults.md); 0: never (a silent
                            # vehicle holds its last command, so that a restarted agent can rejoin). The paper has no failures.
  failsafe_climb: 2.0       # [m] a released vehicle flies its failsafe: it holds the point this far above
                            # where it released, clear of the team (cpf_sim.faults)
  attitude:
    natural_frequency: 25.0 # [rad/s] of the PD attitude loop
    damping_ratio: 0.9

load:
  kind: point               # point (the paper's) | rigid: a box with sides [m], inertia (3 principal moments
                            # or 3 x 3 [kg m^2]; default the solid box's) and attach (a body point [m] per UAV,
                            # or top_corners for 4): docs/rigid_load.md
  heading: path             # a rigid load's desired heading, held level: path (the tangent's plus heading_angle)
  heading_angle_deg: 0.0    # | fixed (heading_angle from north) [deg] (cpf_core.level_formation)
  mass: 1.0                 # [kg]
  drag_area: 0.0945         # [m^2] the point mass's C_d A per world axis, in air (wind:): a 0.3 m box, C_d 1.05
                            # (docs/wind.md)
  drag_coefficient: 1.05    # [-] a rigid load's C_d: its C_d A per body axis is it times its box's face normal
                            # to that axis (docs/rigid_load.md, "In the air"); the point mass's is drag_area

wires:
  length: 3.0               # [m] (scalar or list of N). The paper gives none; see README.

formation:                  # paper eq. (51): rho_i = Rz(l_i) Ry(mu_i) [L_i, 0, 0]
  mu_deg: [60.0, 60.0, 60.0]
  l_deg: [0.0, 120.0, -120.0]
  tilt: true                # load-frame tilt of Sec. VI (equal tensions)
  transition_time: 6.0      # [s] after a loss the survivors move to their re-planned N - 1 slots over this
                            # time, at the load's speed at the loss (cpf_core.replan; docs/faults.md)

path:
  kind: circle              # circle | line | lemniscate | spline
  center: [0.0, 0.0, -10.0] # [m, ned]
  radius: 10.0              # [m]
  start_angle_deg: 0.0      # load starts at center + R (cos, sin) of this angle
  direction: 1              # +1 north->east (clockwise seen from above), -1 the other way

profile:                    # phases in gamma [m]; each is a quintic Bernstein blend (eq. 57)
  - {gamma_start: 0.0,       gamma_end: 20.943951, v_start: 0.5, v_end: 3.0}
  - {gamma_start: 20.943951, gamma_end: 41.887902, v_start: 3.0, v_end: 3.0}
  - {gamma_start: 41.887902, gamma_end: 62.831853, v_start: 3.0, v_end: 0.0}

gains:                      # paper Sec. VIII
  kp: 5.0
  kd: 5.0
  k_psi: 1.0
  k_eta: 20.0
  k1: 30.0
  k2: 30.0

load_control:               # which law the agents fly (cpf_core.load_control; docs/load_control.md, issue 30)
  law: paper                # paper: each UAV tracks its own path, the load follows (the paper's law, with the
                            # tension sharing); tilt: the formation also tilts by the load's error and the
                            # outside force on it, measured from each UAV's own wire (p_i + L u_i)
  kp: 15.0                  # [1/s^2] tilt b = kp e + kd de/dt + ki int e [m/s^2], e [m] the load's error
  kd: 3.0                   # [1/s]   from its path point; chosen on the linear model of docs/load_control.md
  ki: 10.0                  # [1/s^3] (phase margin 58 deg, gain margin 3.6, delay margin 0.73 s)
  filter: 0.05              # [s] 1 / the natural frequency of the observer of the error's rate (damping 0.7)
  max_bias: 8.0             # [m/s^2] |b| is bounded by it (a tilt of 39 deg): above the load's drag per kg in the
                            # fresh breeze and its gust (up to 6 N on 1 kg: docs/load_control.md, "The bound")
  min_tension: 0.5          # [N] a wire below it is slack and measures nothing (the law then holds its b)
  delay: 1.0                # [s] the law fades in after its first measurement, from delay ... (the paper's
  rise: 2.0                 # [s] ... over rise: mission starts with the gammas spread, which the team settles first)
  dob: 2.0                  # [1/s] each UAV also observes the outside force on itself (its drag beyond the model's
                            # D v: the wind) from its own velocity, wire and commands, and takes it off (0: none)
  share: 2.0                # [s] the slow part of each agent's e (this low-pass) is averaged with its neighbours',
                            # riding on the gamma broadcasts: their sensors' biases then do not part their tilts (0: not shared)
  pair_kp: -2.5              # [1/s^2] after a loss that leaves two, b = pair_kp e on the survivors' re-planned frame:
                            # negative, a lagging push that damps the pair's swing (docs/load_control.md, "Two
                            # after a loss"); 0: the paper's law after a loss. With three or more survivors: the paper's.
                            # On a rigid load, the law itself: b = pair_kp e on each wire's attachment point, from
                            # the start and after any re-plan (docs/rigid_load.md, "Damping the swing"; 0 refused)
  pair_delay: 1.6           # [s] ... faded in from this long after the re-plan (half the pair's swing period), over rise
  pair_ki: 0.0              # [1/s^3] on a rigid load, the damper's integral: b = pair_kp e + pair_ki int e, which
                            # carries a steady outside force (the wind's drag) with e -> 0; 0: none. 3 takes a box's
                            # error in a 5 m/s wind from 76 to 9 cm, at a cost in calm air (docs/rigid_load.md, "In
                            # the air"). The pair after a loss has none.
  swing_limit: 1.0          # [m] the team's tilt law applies no b while the agent's own |e| is beyond this (a 19 deg
                            # swing on 3 m wires, outside the small angles the law is designed on), and holds its
                            # integral: in the strong wind's worst seed the team otherwise tilts into the ground
                            # (docs/load_control.md, "The swing limit"); 0: no limit
  tension_yield: 0.5        # [-] the tension sharing's yield kappa (docs/tension_sharing.md) while the team's tilt law
                            # flies: each UAV's command yields kappa times an excess tension along its wire, so it gives
                            # way by (1 + kappa) dT / k_s. The sharing's 0.5 here; lower holds the load stiffer in the
                            # wind at the cost of a wider tension spread, and -1 cancels the measured force along the
                            # wire (docs/load_control.md, "Stiff or yielding")
  shift_kp: 0.0             # [m/m] the team's tilt law also moves its UAV's reference by s = -(shift_kp e + shift_kd de/dt),
  shift_kd: 0.0             # [s]   e less its slow part (share), outside gamma's dynamics: the load answers a
                            # shift at once, through its wires, where a tilt acts through the wires' angles. 0, 0: none
                            # (docs/load_control.md, "The shift")

sensors:                    # what each agent measures of its own UAV and wire (cpf_core.sensors; docs/load_control.md):
  seed: 1                   # perfect in the paper (every level 0). Seeded noise per UAV and step:
  position: 0.0             # [m] on each axis of the UAV's position (GNSS/INS)
  velocity: 0.0             # [m/s] ... of its velocity
  tension: 0.0              # [N] on the wire's tension (load cell) ...
  tension_bias: 0.0         # [N] ... and its constant offset per UAV
  angle: 0.0                # [deg] on the wire's direction (cable-angle encoder) ...
  angle_bias: 0.0           # [deg] ... and its constant misalignment per UAV

graph: complete             # complete | line | ring | star | {ids: [...], edges: [[i, j], ...]}

comm:                       # how gamma crosses the network (cpf_core.comm; docs/comm.md)
  threshold: 1.0e-3         # [m] an agent broadcasts gamma when it leaves the estimate its neighbours
                            # hold (its last broadcast carried along the speed profile); 0: every step
  heartbeat: 0.5            # [s] ... and at least this often
  repeat: 0                 # after a threshold broadcast, this many fresh ones ... (0: measured to buy
                            # no accuracy, the estimate of a lost one is already close: docs/comm.md)
  repeat_interval: 0.05     # [s] ... this far apart (a lost broadcast is not the last word for a heartbeat)
  delay: 0.0                # [s] least sim time from a broadcast to its arrival (per link: links: [...])
  jitter: 0.0               # [s] the delay is drawn per message in [delay, delay + jitter)
  loss: 0.0                 # [0..1] long-run probability that a broadcast is lost on a link (deterministic)
  burst: 0.0                # [s] mean length of a loss burst (Gilbert-Elliott); 0: independent losses
  seed: 1                   # of the link draws
  links: []                 # per directed link: [{from: i, to: j, delay, jitter, loss, burst}, ...]
  outages: []               # [{uav: i, start: s, end: s} or {from: i, to: j, start: s, end: s}, ...]

wind: null                  # the air (cpf_core.wind; docs/wind.md). null: the paper's calm air, with the UAVs'
                            # linear drag D v in the plant and none on the load. A mapping: the air, acting
                            # on each body through its quadratic drag (uavs.drag_area, load.drag_area) in place
                            # of D v; every part optional (config/wind.yaml has all of them):
                            #   mean: {speed [m/s], direction [ned, where the air goes], height [m], shear:
                            #          none | power (exponent) | log (roughness [m])}
                            #   turbulence: {seed, sigma [m/s] | w20 [m/s at 20 ft], height [m], scale [m] x3,
                            #                step [m]}   (Dryden, MIL-F-8785C low altitude; frozen, Taylor)
                            #   gusts: [{amplitude [m/s], direction [ned], start [s], duration [s] | length [m]}]
disturbance:                # pushes stated in newtons, not air (cpf_core.disturbance; config/gust.yaml has one)
  pushes: []                # [{target, shape: one_minus_cos | constant, amplitude [N], direction, start [s], duration [s]}, ...]

faults: []                  # vehicles that fail in flight: [{uav: k, at: t [s sim], kind: release | agent_dies}, ...]
                            # (cpf_core.faults; docs/faults.md). None in the paper.

ground: null                # no ground (the paper): the load starts in the air, in the formation's first pose,
                            # and the mission ends in the air. A plane: {height: [m] above the origin (z = -height,
                            # ned), friction: Coulomb coefficient [-]}; the mission then starts and ends on it
                            # (phases:; docs/physics.md "Ground"; docs/pickup.md)
phases:                     # the mission from the ground and back (with ground: only; cpf_core.phases)
  pad_radius: 2.0           # [m] each UAV's pad: this far from the load, in its slot's direction (< the wire)
  pickup_slack: 0.3         # [m] TAKEOFF ends this far inside each wire's length (wires slack)
  takeoff_time: 6.0         # [s] TAKEOFF: pads -> pick-up pose
  pretension_time: 6.0      # [s] PRETENSION: out to the wires' length (first half), tensions 0 -> shares (second)
  lift_time: 14.0           # [s] LIFT: the load from the ground to the start of the path, rest to rest
  lower_time: 14.0          # [s] LOWER: from where TRANSPORT ends to the set-down point
  release_time: 4.0         # [s] RELEASE: tensions -> 0
  land_time: 8.0            # [s] LAND: to the pads beside the load
  rest_speed: 0.05          # [m/s] the load is at rest below this speed (the LIFT, TRANSPORT and LOWER gates)
  touch_depth: 0.05         # [m] LAND aims this far below the ground, so that the UAVs touch down; LOWER ends
                            # with the load at rest on the ground or less than this above it
  lift_check: 0.5           # [m] LIFT holds if the load is still on the ground once the formation has risen this
  timeout: 15.0             # [s] a gate still closed this long after its phase's nominal time: HOLD
  set_down: null            # [x, y] [m, ned] where the load is set down; null: below the end of the path

initial:
  gamma: [0.0, 0.5, 1.0]    # [m] initial path parameter per agent; spread so coordination has work
  # Without 'uav_positions', the system starts at rest in the formation's pose at gamma = 0.

sim:
  rate: 100.0               # [Hz] RK4 physics rate
  gravity: 9.81             # [m/s^2]
  air_density: 1.225        # [kg/m^3] ISA at sea level, 15 degC (the drag in wind:)
  baumgarte_omega: 20.0     # [rad/s] constraint drift stabilisation
  baumgarte_zeta: 1.0
  lockstep_timeout: 2.0     # [s wall] per step, after start-up, before a missing command is held stale
  startup_timeout: 60.0     # [s wall] to wait for the first command of every agent
