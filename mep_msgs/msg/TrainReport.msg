# The outcome of a training request (skill_server/train, action skill_server/train).
uint32 steps               # primitive steps of this request (the steps used)
uint64 total_steps         # primitive steps of the learner's life
float64 seconds
string[] skills
uint32 arms
uint32 episodes
bool cancelled
uint32 budget              # the request's cap: its steps, or parameter train_steps when it asked for 0
bool until_learned         # whether the request trained until learned (its stop, or the parameter until_learned)
string stopped_because     # why it ended: "budget" (all steps spent), "learned" (until_learned), "cancelled"
