# The outcome of a request: OK, or the reason it was refused or failed (a code and a message
# naming what is wrong). Every mep service response and action result carries one.
uint8 OK = 0
uint8 BUSY = 1             # another long request is running; retry later
uint8 NO_WORLD = 2         # the world is not connected yet (waiting for world/describe)
uint8 UNKNOWN_SKILL = 3    # no skill of that name (see skill_server/list)
uint8 UNKNOWN_ACTION = 4   # no primitive action of that name (see world/describe)
uint8 BAD_REQUEST = 5      # a request field is out of range; the message names the field
uint8 WORLD_ERROR = 6      # the world did not answer in time, or refused the step
uint8 CONFIG = 7           # the node is not configured for this (e.g. library_path not set)
uint8 LIBRARY_ERROR = 8    # a library file was refused (the message names the field)
uint8 CANCELLED = 9        # cancelled by a cancel request or an action cancel
uint8 FAILED = 10          # ran to the end of its budget without reaching the effect
uint8 REFUSED = 11         # the world refused to act (a safety guard, a stale feature)
uint8 FILE_ERROR = 12      # a file was refused (a symlink met, not a regular file, a recording's) or the OS failed: the message names the path
uint8 INTERNAL = 255       # a bug: the message has the exception; the node keeps serving

uint8 code
string message
