# Run progress, latched (reliable, transient local, depth 1), published by axle_load_source on
# every change. A module started mid-run (a swap) reads acked_step of its stage to know where to
# continue.
std_msgs/Header header        # stamp: simulated time of the last published step
int64 published_step          # last AxleLoads step published (-1 before the first)
uint64 n_steps                # last step index of the run
string[] stages               # stages that must acknowledge every step
int64[] acked_step            # per stage: last acknowledged step (-1: none yet)
string[] stage_nodes          # per stage: the node that acknowledged last ("" if none)
bool waiting                  # true while the source is held back by a missing or slow stage
bool finished                 # true once every stage acknowledged the last step
bool aborted                  # true if the run was stopped before its end (see message)
string message                # human-readable state, e.g. what the source waits for
