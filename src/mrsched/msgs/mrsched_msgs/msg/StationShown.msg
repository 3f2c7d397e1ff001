# The last reward shown at a station: the participant's and the agent's (each none, or one value).
float64[<=1] user
float64[<=1] agent
