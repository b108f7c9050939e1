# One consistent snapshot of the simulated UAV-wire-load system, published once per physics step.
# header.stamp is the simulated time of this state; header.frame_id is "ned".

uint8 MODE_LOCKSTEP = 0
uint8 MODE_REALTIME = 1

std_msgs/Header header
uint64 step                                # physics step index k: this is the state after k steps
float64 dt                                 # physics step [s]
uint8 mode                                 # MODE_*

UavState[] uavs                            # one per UAV, ordered by id (uavs[i].id == i + 1)
LoadState load

uint32 slack_transitions                   # total taut <-> slack transitions so far [count]
uint32 rejected_commands                   # total commands rejected so far (NaN/inf, unknown id, wrong step) [count]
uint32 saturated_commands                  # total commands saturated so far [count]
uint32 stale_commands                      # total (uav, step) pairs integrated with a held stale command [count]
uint32 late_commands                       # total (uav, step) pairs integrated with a command older than that UAV's command_latency (held, late or skipped) [count]
uint32 paced_steps                         # realtime: steps the sim started late, waiting for a command due within its latency (the clock slowed) [count]
uint32 model_breaks                        # steps at which the physics left its model (a UAV touching the load, an integration it could not bring within 1e-7 m): logged with the reason [count]
uint32 rejected_faults                     # fault requests refused so far (scenario faults are checked at load; /cpf/inject_fault: unknown UAV, a time not after the state in force, a second fault on a UAV, fewer than two UAVs left) [count]
uint32 contact_events                      # total touchdowns and lift-offs of every body (UAVs and load) on the ground so far (scenario ground:) [count]
float64 max_constraint_residual            # max over wires of the violation of ||p_i - p_l|| <= L_i at this step: | ||p_i - p_l|| - L_i | taut, max(0, ||p_i - p_l|| - L_i) slack [m]
bool finished                              # true on the last state of the run: the sim stops after publishing it
