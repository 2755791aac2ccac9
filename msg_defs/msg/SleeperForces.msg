# Rail-seat forces on the sleepers at one output step (published by rail_beam_solver).
std_msgs/Header header        # stamp: simulated time of this step
uint64 step                   # output step index (same as the AxleLoads step it answers)
string run_id                 # run this step belongs to (set by the source; see RunStatus)
string stage                  # flow-control stage of the producer ("source" for the source's own data)
string instance               # producing instance (node + random id): tells restarted instances apart
string source                 # producing node and method, e.g. "rail_beam_solver/dynamic"
uint32[] sleeper_id           # sleeper ids (0 = first sleeper along +y): every sleeper, or on a long track
                              #   (rail.window) the band of consecutive sleepers around the moving window;
                              #   the sleepers not listed carry no force (the rail there is at rest)
float64[] position            # m, sleeper positions along the track
float64[] force_left          # N, compression positive, left rail seat
float64[] force_right         # N, compression positive, right rail seat
float64[] force_peak_left     # N, largest left rail-seat force over the internal time steps of this output
                              #   step (a dynamic or coupled solver takes several per output step; the peak
                              #   of an impact falls between output steps); static: = force_left
float64[] force_peak_right    # N, the same, right rail seat
float64[] force_min_left      # N, smallest left rail-seat force over those internal steps
float64[] force_min_right     # N, the same, right rail seat
