# What the recorder records (topic recorder/status, latched; republished on every change).
builtin_interfaces/Time stamp
string bag                 # the bag directory being written
string[] topics            # the topics subscribed so far
uint64 messages            # messages written so far
uint64 oversized           # messages refused for their size (parameter max_message_kb), never written
uint64 dropped             # messages not written because the bag reached a cap (max_total_mb, max_files)
string stopped             # '' while recording; else why the bag stopped growing (the cap and its value)
uint64 recovered           # world/transitions that DDS dropped, fetched from world/history and written (fill_gaps)
uint64 unrecovered         # world steps neither on the topic nor in the world's history when asked for
