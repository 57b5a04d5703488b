# The arm the skill server would run now for a skill (skill_server/propose): the same choice execute makes.
string skill
bool[] state
string[] arm
string reason              # why this arm: ucb | greedy | direct | repair | holds | frontier
float64 probability        # the success model's estimate for this arm here
ArmScore[] scores          # every arm with its estimate and UCB score
