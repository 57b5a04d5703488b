# What the skill server serves (skill_server/list).
string world
string[] skills
bool busy
string running             # the request running now ('' = none)
uint64 observations        # transitions learned from others
uint64 rejected            # messages refused at the validation point (bad values, strangers)
uint64 unrecovered         # steps of a world neither caused nor learned: gone from its history before fetched
