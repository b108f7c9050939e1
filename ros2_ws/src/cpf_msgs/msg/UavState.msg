# State of one multirotor in a SystemState snapshot.
# World frame is NED ("ned"), body frame is FRD. Quaternion: body -> world.

uint8 FAULT_NONE = 0
uint8 FAULT_RELEASE = 1                    # its hook was released on request (a `release` fault: scenario faults:, /cpf/inject_fault)
uint8 FAULT_AGENT_DIES = 2                 # its agent was made to stop answering (an `agent_dies` fault); the hook holds until the failsafe releases it
uint8 FAULT_FAILSAFE = 3                   # the vehicle's failsafe released its hook: its command had been held (stale) for failsafe_timeout

uint32 id                                  # UAV id, 1..N

geometry_msgs/Pose pose                    # position [m, ned]; orientation body(FRD) -> ned
geometry_msgs/Vector3 velocity             # linear velocity [m/s, ned]
geometry_msgs/Vector3 angular_velocity     # body rates p, q, r [rad/s, FRD body]

geometry_msgs/Vector3 cable_force          # force of the wire on this UAV [N, ned] (tau_L,i)
float64 tension                            # wire tension [N], >= 0; 0 while slack
bool taut                                  # true while the wire is in the constraint set (pulling)
float64 constraint_residual                # violation of ||p_i - p_l|| <= L_i [m]: | ||p_i - p_l|| - L_i | taut, max(0, ||p_i - p_l|| - L_i) slack

float64 thrust                             # applied collective thrust [N], along body -z
geometry_msgs/Vector3 commanded_force      # desired force being applied [N, ned], after saturation
bool command_stale                         # true if the command for this step timed out (last one held)
bool command_saturated                     # true if the command was saturated (thrust or tilt limit)
geometry_msgs/Vector3 external_force       # push acting on this UAV over the step from this state (scenario disturbance:) [N, ned]; the air's force is drag_force; the controller sees neither
uint64 gamma_step                          # gamma_step of the newest accepted command (ForceCommand.gamma_step): the newest gamma of this UAV that exists
uint32 command_latency                     # state-to-command latency [steps]: a command answering this state acts from step + command_latency (scenario uavs.latency_steps)
uint32 command_age                         # [steps] from the state the command in force (the one that made this state) answered to the step it acted on: command_latency when on time, more while held or late
uint8 fault                                # FAULT_*: the fault in force on this UAV (FAULT_NONE while healthy)
bool released                              # its hook has released: the wire no longer holds the load (tension 0, taut false), the vehicle flies its failsafe hold clear of the team (cpf_sim.faults) and is no longer in the mission
float64 released_at                        # [s sim] when its hook released; -1 while attached
bool on_ground                             # resting on the ground (scenario ground:): in the contact constraint set; always false without a ground
float64 normal_force                       # [N] the ground's normal force on it, >= 0; 0 off the ground
uint32 contact_events                      # touchdowns and lift-offs of this UAV so far [count]
geometry_msgs/Vector3 wind                 # [m/s, ned] the air's velocity at this UAV (scenario wind:; docs/wind.md); 0 in calm air (no wind: section)
geometry_msgs/Vector3 drag_force           # [N, ned] the air's force on this UAV: in air 1/2 rho C_dA |wind - velocity| (wind - velocity), held over the step from this state; in calm air the plant's linear -D velocity at this state
