# The outcome of a training request (skill_server/train, action skill_server/train).
uint32 steps               # primitive steps of this request
uint64 total_steps         # primitive steps of the learner's life
float64 seconds
string[] skills
uint32 arms
uint32 episodes
bool cancelled
