# The public part of a world (world/describe, topic world/description latched): names and known
# effects, never hidden conditions or noise.
builtin_interfaces/Time stamp
string name
string session
string[] features
ActionDescription[] actions
uint32 episode_length
Assignment goal            # the world's test goal
Assignment[] curriculum    # optional sub-goals
bool[] state               # the state when described
