# One arm of a skill: its action sequence and its statistics.
string[] elements          # primitive actions and skill:<name> elements, in order
uint32 n_s                 # successful executions
uint32 n_t                 # executions
uint32 length
bool initial               # cut from the history (true) or refined from another arm (false)
string model               # success model class ("counts" until it is fitted)
