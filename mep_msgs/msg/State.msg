# The world's current state (topic world/state, latched; the reply of world/observe and world/reset).
# values[i] is the value of feature i of the world's description (world/describe).
builtin_interfaces/Time stamp
string world
string session             # one id per world process: (session, seq) identifies a transition
uint32 episode
uint32 step                # primitive steps since the episode's reset
uint64 seq                 # seq of the last transition of this session (0 = none yet)
bool[] values
string[] true_features     # names of the features that are true (for people reading echo output)
