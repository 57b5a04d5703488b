# One skill of the library: its intended effect, its statistics and its arms.
string name
FeatureValue effect
uint32 attempts
uint32 successes
uint32 retired
ArmStats[] arms
