# Diagnostics of agent i, published every status_period of sim time (agent parameter, default
# 0.1 s; 0 = every answered step) and on every step computed with a stale neighbour; while a
# state waits for the mission or the graph, STATE_WAITING_FOR_MISSION at most once a second.

uint8 STATE_WAITING_FOR_MISSION = 0
uint8 STATE_RUNNING = 1
uint8 STATE_FINISHED = 2
# Mission phases (cpf_core.phases; README "From the ground and back"): a mission without a ground is TRANSPORT throughout
uint8 PHASE_TAKEOFF = 1                    # from the pads to the pick-up pose, wires slack
uint8 PHASE_PRETENSION = 2                 # wires tightened, then the designed tensions ramped from 0 to the shares; load on the ground
uint8 PHASE_LIFT = 3                       # the formation climbs until the load is at the start of the path
uint8 PHASE_TRANSPORT = 4                  # the path-following mission of the paper
uint8 PHASE_LOWER = 5                      # descend until the load is on the ground at the set-down point
uint8 PHASE_RELEASE = 6                    # the designed tensions ramped to 0
uint8 PHASE_LAND = 7                       # land on the pads beside the load
uint8 PHASE_DONE = 8                       # landed, motors off
uint8 PHASE_HOLD = 9                       # a phase timed out (phase_reason): the team holds where it was, tensions ramped to 0 if the load is on the ground
uint8 STATE_LEFT_TEAM = 3                  # its UAV's hook has released (UavState.released): it left the team and answers no more states

std_msgs/Header header
uint32 uav_id
uint64 step                                # state step answered
uint8 state                                # STATE_*

float64 path_error                         # ||z1|| = ||p - p_d(gamma)|| [m]
float64 yaw_error                          # z_psi [rad]
float64 gamma                              # [m]
float64 gamma_dot                          # [m/s]
float64 eta                                # along-track speed error gamma_dot - v_L(gamma) [m/s]
float64 v_tilde                            # coordination input [m/s^2]

uint32[] neighbors                         # ids of the neighbours in the graph in force
float64[] neighbor_gamma_age               # age of each neighbour's last gamma [s, sim time]; -1 if never heard
bool[] neighbor_stale                      # true if that neighbour's gamma for this step timed out
uint32 stale_steps                         # steps computed with at least one stale neighbour [count]
uint32 ignored_gammas                      # gammas ignored: undecodable, NaN/inf, wrong sender id, implausible value, future step [count]
uint32 rejected_missions                   # /cpf/mission messages rejected (the mission in force is kept) [count]
uint32 rejected_graphs                     # /cpf/comm_graph messages rejected (the graph in force is kept) [count]
uint32 rejected_states                     # /cpf/state messages it could not answer (undecodable, no row for it, bad dt, non-finite) [count]
uint32 gammas_sent                         # distinct gammas (tags) this agent has broadcast on /uav<i>/gamma [count]
uint32 gammas_received                     # distinct valid neighbour gammas (sender, tag) the link model let through [count]
uint32 gammas_dropped                      # distinct valid neighbour gammas the link model dropped (loss) [count]
uint32 states_skipped                      # states that passed by unanswered because the agent was behind (realtime) [count]
uint32 command_latency                     # this UAV's state-to-command latency the law compensates [steps] (UavState.command_latency)
uint32 command_age                         # age of this UAV's command in force when the state was made [steps] (UavState.command_age): command_latency when on time
float64 compute_time                       # wall time this agent took to answer the state of this status [s wall] (statuses are samples: every status_period)
uint32[] lost                              # ids of the UAVs the team has lost (UavState.released), in the order lost: the formation and graph in force are re-planned without them (cpf_core.replan)
float64 transition                         # progress 0..1 of the move to the re-planned formation; 1 when none is in progress
uint8 phase                                # PHASE_*: the phase this state was answered in; every agent derives it from the states alone (cpf_core.phases.PhaseMachine), so all agree
float64 phase_time                         # [s sim] time spent in this phase so far
string phase_reason                        # why the team holds (PHASE_HOLD), e.g. "PRETENSION timed out: the wire of UAV 2 never went taut"; '' otherwise
