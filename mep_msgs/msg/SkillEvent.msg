# A learner event (topic skill_server/events).
string ARM_CREATED = "arm_created"
string ARM_REFINED = "arm_refined"
string ARM_RETIRED = "arm_retired"
string ARM_SELECTED = "arm_selected"
string SKILL_EXECUTED = "skill_executed"

builtin_interfaces/Time stamp
string event
string skill
string[] arm
KeyValue[] data            # event details (probability, reason, parent arm, ...)
