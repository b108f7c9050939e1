"""AgentStatus.STATE_* (cpf_msgs/msg/AgentStatus.msg) for the pure modules, which do not import
cpf_msgs: an agent's runtime reports them, the bag tools read them (tests/test_msg_constants.py ties
them to the .msg)."""

STATE_WAITING_FOR_MISSION = 0   # a state waits for the mission or the graph
STATE_RUNNING = 1
STATE_FINISHED = 2
STATE_LEFT_TEAM = 3             # its UAV's hook has released: it left the team
