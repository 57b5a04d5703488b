# The outcome of one skill execution (skill_server/execute, action skill_server/execute_skill).
Reply reply                # OK when the effect was reached; else FAILED, CANCELLED or a refusal code
string skill
bool success
uint32 steps               # primitive steps taken
uint32 budget              # the step budget it ran under
string[] arm               # elements of the arm that ran (primitive actions and skill:<name>)
bool cancelled
float64 seconds
bool[] start_state
bool[] end_state
