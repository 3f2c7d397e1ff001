# A trial that just ended: the station pressed and its reward, and the agent's (agent_station -1: no agent).
uint32 trial
uint32 station
float64 reward
int32 agent_station
float64 agent_reward
