# A primitive action as the learner may know it: its name and its known effect (never its
# hidden condition).
string name
FeatureValue[] effects
