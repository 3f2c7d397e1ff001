# A study session's state (topic /study/s/<session token>/state): which session, how far, the robots, the rewards
# shown per station (index = station), the agent's total (case 2 only) and the trial that just ended, if any.
int64 session
int32 case
bool practice
int32 case_index
uint32 cases
string label
uint32 seq
uint32 trials
uint32 trials_done
bool busy
bool done
float64 total_reward
StudyRobot[] robots
StationShown[] shown
float64[<=1] agent_total_reward
StudyTrial[<=1] last_trial
