# Rail state at one output step (published by rail_beam_solver).
std_msgs/Header header        # stamp: simulated time of this step
uint64 step                   # output step index
string run_id                 # run this step belongs to (set by the source; see RunStatus)
string stage                  # flow-control stage of the producer ("source" for the source's own data)
string instance               # producing instance (node + random id): tells restarted instances apart
string source                 # producing node and method
float64[] y                   # m, positions along the track of the values below (rail nodes: every
                              #   node, or on a long track the moving window's; the rail outside is at rest)
float64[] deflection          # m, downward positive (left rail; the right rail is identical
                              #   unless the wheel loads differ, then see deflection_right)
float64[] moment              # N m, sagging positive (M = -EI w'')
float64[] deflection_right    # m, right rail; empty when equal to the left rail
float64[] deflection_at_sleepers  # m, left rail deflection at the sleepers first_sleeper, first_sleeper + 1, ...
                              #   (every sleeper, or on a long track the band of SleeperForces; zero outside)
uint32 first_sleeper          # id of the first sleeper of deflection_at_sleepers (0: from the first sleeper)
float64 compute_s             # s, time this instance has spent computing (its rail solver's steps and
                              #   resets, outputs included; CPU time of its thread) up to and including this step;
                              #   a successor (swap, respawn) or a restarted process counts from 0
