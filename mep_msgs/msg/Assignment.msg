# A conjunction of feature values (a goal or a sub-goal of a curriculum).
FeatureValue[] values
