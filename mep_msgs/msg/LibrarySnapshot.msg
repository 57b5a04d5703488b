# Summary of the skill library (topic skill_server/library, latched).
builtin_interfaces/Time stamp
string world
uint64 observations        # transitions learned from others (not caused by this server)
uint64 steps               # primitive steps the learner has taken
uint32 n_skills
uint32 n_arms
uint32 n_retired
SkillStats[] skills
Condition[] conditions     # learned preconditions (empty for variants that learn none)
