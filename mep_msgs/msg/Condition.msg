# A primitive action's precondition as the learner has learned it from its successes and failures.
uint8 UNKNOWN = 0          # not enough evidence yet
uint8 ALL = 1              # every literal must hold (a conjunction)
uint8 ANY = 2              # one literal suffices (a disjunction)
uint8 NONE = 3             # no precondition: the action works anywhere

string action
uint8 form
FeatureValue[] literals
uint32 successes           # evidence it was fitted on
uint32 failures
uint32 errors              # observations the condition does not explain (noise)
