# One arm's estimate in a state (part of a Proposal).
string[] elements
float64 probability
float64 ucb
uint32 n_s
uint32 n_t
