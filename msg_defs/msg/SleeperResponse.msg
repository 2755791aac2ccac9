# Response along one sleeper at one output step (published by sleeper_solver).
std_msgs/Header header        # stamp: simulated time of this step
uint64 step                   # output step index
string run_id                 # run this step belongs to (set by the source; see RunStatus)
string stage                  # flow-control stage of the producer ("source" for the source's own data)
string instance               # producing instance (node + random id): tells restarted instances apart
string source                 # producing node, sleeper type and method
uint32 sleeper_id
string sleeper_type           # e.g. "standard", "innovative"
float64[] y                   # m from the sleeper's left end (nodes of the sleeper mesh)
float64[] deflection          # m, downward positive
float64[] pressure            # Pa, ballast pressure, compression positive
float64[] moment              # N m, sagging positive
float64[] shear               # N, V = dM/dy
float64 force_left            # N, rail-seat force that loaded this step
float64 force_right           # N
float64 mean_pressure         # Pa, bearing-area mean of the pressure
float64 delta_p               # Pa, max - min of the pressure along the sleeper
float64 compute_s             # s, time this instance has spent computing (the steps and resets of all its
                              #   sleepers; CPU time of its thread) up to and including this step (the same in each
                              #   of its messages of a step); a successor or a restarted process counts from 0
