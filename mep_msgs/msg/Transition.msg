# One primitive step (topic world/transitions, lossless; the reply of world/act).
builtin_interfaces/Time stamp
uint64 seq                 # +1 per step over the life of one world process (its session)
string session
string world
string action
uint32 action_index        # index into the description's actions
uint32 episode
uint32 step
bool[] before              # feature values before the step (description order)
bool[] after               # feature values after the step (effect, hidden condition and noise applied)
