# What the recorder records (topic recorder/status, latched; republished on every change).
builtin_interfaces/Time stamp
string bag                 # the bag directory being written
string[] topics            # the topics subscribed so far
uint64 messages            # messages written so far
