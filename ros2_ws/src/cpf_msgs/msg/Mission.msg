# The mission: load path, speed profile, formation and gains. Published transient_local.
# Each agent derives its own path p_d,i(gamma) from this (paper Sec. VI-VII).

uint8 PATH_CIRCLE = 0                      # origin = centre, radius, heading = start angle, direction
uint8 PATH_LINE = 1                        # origin = start, heading = direction [rad from north], length
uint8 PATH_LEMNISCATE = 2                  # origin = centre, radius = half-width a, heading = rotation
uint8 PATH_SPLINE = 3                      # waypoints (C2 spline, arc-length parameterised)

std_msgs/Header header                     # frame_id "ned"
string name                                # scenario name
uint32 revision                            # increases on every republish with changed content

# Load path p_L(s), s = arc length [m]
uint8 path_kind                            # PATH_*
geometry_msgs/Point path_origin            # [m, ned]
float64 path_radius                        # [m]
float64 path_heading                       # [rad]
float64 path_length                        # [m], PATH_LINE only
int8 path_direction                        # +1 clockwise seen from above (NED: towards east from north), -1 counter-clockwise
geometry_msgs/Point[] path_waypoints       # [m, ned], PATH_SPLINE only

SpeedPhase[] profile                       # phases in increasing gamma
float64 gamma_end                          # mission ends when the formation's gamma reaches this [m]

FormationSlot[] formation                  # one per UAV, ordered by id
bool tilt_enabled                          # load-frame tilt of Sec. VI (eqs. 54-55); true by default
float64 load_mass                          # m_l [kg] of the payload (the designed wire tensions, docs/tension_sharing.md); 0: unknown
float64 gravity                            # g [m/s^2]
bool load_heading_fixed                    # a rigid load's desired heading, held level (cpf_core.level_formation): true, load_heading; false, the path's tangent plus load_heading
float64 load_heading                       # [rad] from north (fixed) or from the path's tangent; unused with a point mass

# Losing a vehicle (cpf_core.replan; README "Losing a vehicle")
float64 transition_time                    # [s] after a loss the survivors move to their re-planned slots over this time (scenario formation.transition_time)
uint32[] lost                              # UAVs lost so far (hooks released), in the order lost: this revision is the re-plan without them; empty before any loss

# From the ground and back (scenario ground: and phases:; cpf_core.phases; README "From the ground and back")
bool ground                                # true: the mission starts with the load on the ground and ends with it set down, through the phases of AgentStatus.PHASE_*; false: the paper's mission in the air
float64 ground_height                      # [m] height of the ground plane above the origin: the plane z = -ground_height [ned]
float64 ground_friction                    # Coulomb coefficient of the ground [-] (the sim's; for the record)
float64 pad_radius                         # [m] horizontal distance of each UAV's pad from the load, at its slot's azimuth
float64 load_rest_height                   # [m] a rigid load's centre of mass above the ground when it rests level on it (its box's half height); 0: a point mass
float64 pickup_slack                       # [m] TAKEOFF ends this far inside each wire's length (wires slack)
float64 takeoff_time                       # [s] nominal duration of TAKEOFF
float64 pretension_time                    # [s] of PRETENSION: the wires tightened in the first half, the tensions ramped in the second
float64 lift_time                          # [s] of LIFT
float64 lower_time                         # [s] of LOWER
float64 release_time                       # [s] of RELEASE (and of the tension ramp-down in HOLD)
float64 land_time                          # [s] of LAND
float64 rest_speed                         # [m/s] the load is at rest below this speed (the LIFT, TRANSPORT and LOWER gates)
float64 touch_depth                        # [m] LAND aims this far below the ground, so that the UAVs touch down; LOWER ends with the load at rest on the ground or less than this above it
float64 lift_check                         # [m] LIFT holds if the load is still on the ground once the formation has risen this much
float64 phase_timeout                      # [s] a phase whose gate is still closed this long after its nominal duration times out (PHASE_HOLD)
geometry_msgs/Point set_down               # [m, ned] where the load is set down (z: the ground)

# The law the agents fly (scenario load_control:; cpf_core.load_control; docs/load_control.md; issue 30)
uint8 LAW_PAPER = 0                        # each UAV tracks its own path, the load follows (the paper's law, tension sharing)
uint8 LAW_TILT = 1                         # ... and the formation tilts by the load's error and the outside force on it
uint8 law                                  # LAW_*
float64 load_kp                            # [1/s^2] tilt b = load_kp e + load_kd de/dt + load_ki int e [m/s^2], e [m] the load's error from its path point (LAW_TILT)
float64 load_kd                            # [1/s]
float64 load_ki                            # [1/s^3]
float64 load_filter                        # [s] 1 / natural frequency of the observer of the error's rate (> 0; 0: a Mission without the law's fields)
float64 load_max_bias                      # [m/s^2] bound on |b|
float64 load_min_tension                   # [N] a wire below it is slack and measures nothing
float64 load_delay                         # [s] the law fades in after its first measurement from this ...
float64 load_rise                          # [s] ... over this
float64 load_dob                           # [1/s] bandwidth of each UAV's observer of the outside force on itself (0: none)
float64 load_share                         # [s] the slow part of the tilt is agreed with the neighbours over this (PathParameter.load_bias_*; 0: not shared)
float64 load_pair_kp                       # [1/s^2] after a loss that leaves two: b = load_pair_kp e on the survivors' frame (any sign; 0: the paper's law after a loss)
float64 load_pair_delay                    # [s] ... faded in from this long after the re-plan, over load_rise
float64 load_pair_ki                       # [1/s^3] on a rigid load, the damper's integral: b = load_pair_kp e + load_pair_ki int e (0: none; the pair after a loss has none)
float64 load_swing_limit                   # [m] the team's tilt law applies no b while the agent's own load error is beyond it, and holds its integral (0: no limit; the pair's and a rigid load's law: none)
float64 load_tension_yield                 # [-] the tension sharing's yield kappa while the team's tilt law flies, in [-1, 1]: each UAV's command yields kappa times an excess tension along its wire, -1 cancelling the measured force along it (docs/load_control.md, "Stiff or yielding"); NaN: the sharing's own (docs/tension_sharing.md), as an older Mission without this field reads; the field's default 0.0 is kappa 0, not the sharing's own
float64 load_shift_kp                      # [m/m] the team's tilt law also moves its UAV's reference by s = -(load_shift_kp e + load_shift_kd de/dt), e less its slow part (load_share), outside gamma's dynamics (docs/load_control.md, "The shift"); 0 and 0: none, as an older Mission without these fields reads
float64 load_shift_kd                      # [s] ... the rate's gain of that shift

# The agents' sensing of their own UAV and wire (scenario sensors:; cpf_core.sensors): all 0, perfect
uint32 sensor_seed                         # the white noise of UAV i at step k is drawn with (seed, i, k)
float64 sensor_position                    # [m] noise on each axis of the position (std)
float64 sensor_velocity                    # [m/s] ... of the velocity
float64 sensor_tension                     # [N] white noise on the wire's tension
float64 sensor_tension_bias                # [N] its constant offset per UAV
float64 sensor_angle                       # [deg] white noise on the wire's direction
float64 sensor_angle_bias                  # [deg] its constant misalignment per UAV
float64 sensor_position_time               # [s] the position's error is Gauss-Markov of this correlation time (0: white)
float64 sensor_velocity_time               # [s] ... the velocity's

# Gains (paper Sec. VIII defaults)
float64 kp                                 # K_p = kp I [1/s]
float64 kd                                 # K_d = kd I [N s/m]
float64 k_psi                              # [1/s]
float64 k_eta                              # [1/s]
float64 k1                                 # K1 = k1 I coordination gain
float64 k2                                 # K2 = k2 I coordination gain

# How gamma crosses the network (cpf_core.comm): event-triggered broadcast and the link model
float64 comm_threshold                     # [m] broadcast when |gamma - gamma_hat| > this; 0: on every step
float64 comm_heartbeat                     # [s sim] broadcast at least this often
float64 comm_delay                         # [s sim] delay of every link without its own
float64 comm_loss                          # [0..1] loss probability of every link without its own
uint32 comm_seed                           # seed of the deterministic loss draws
uint32[] comm_link_from                    # link k: from this sender ...
uint32[] comm_link_to                      # ... to this receiver (directed)
float64[] comm_link_delay                  # [s sim]
float64[] comm_link_loss                   # [0..1]
float64[] comm_link_jitter                 # [s sim]
float64[] comm_link_burst                  # [s sim]
uint32 comm_repeat                         # fresh broadcasts after a threshold event ...
float64 comm_repeat_interval               # [s sim] ... this far apart
float64 comm_jitter                        # [s sim] the delay is drawn per message in [delay, delay + jitter)
float64 comm_burst                         # [s sim] mean loss burst (Gilbert-Elliott); 0: independent losses
# outage k: the broadcasts tagged in [start, end) are lost on every link of comm_outage_uav[k] (> 0),
# or (comm_outage_uav[k] = 0) on the directed link comm_outage_from[k] -> comm_outage_to[k]
uint32[] comm_outage_uav
uint32[] comm_outage_from
uint32[] comm_outage_to
float64[] comm_outage_start                # [s sim]
float64[] comm_outage_end                  # [s sim]
