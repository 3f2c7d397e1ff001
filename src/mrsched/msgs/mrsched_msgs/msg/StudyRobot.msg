# A robot of the study's arena: "user" (the participant's) or "agent" (the DARTS agent's), its cell, whether it
# is moving and the station it is heading to (-1: none).
string id
Cell cell
bool moving
int32 target
