# Progress of a long request (topics skill_server/feedback and goal_executor/feedback).
builtin_interfaces/Time stamp
string source              # node name
string kind                # train | execute | goal
uint32 done
uint32 total
string message
