# One binary feature and its value: a literal of a goal or a known effect of an action.
string feature
bool value
