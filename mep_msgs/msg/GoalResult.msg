# The outcome of pursuing a goal (goal_executor/run, action goal_executor/run_goal; also topic
# goal_executor/result).
Reply reply
FeatureValue[] goal
bool success
uint32 steps
uint32 budget
uint32 attempts            # skill calls made
string[] skills            # the skills called, in order
bool cancelled
float64 seconds
bool[] start_state
bool[] end_state
uint32 run                 # 1, 2, ... per goal_executor process
