# Wheel-rail contact of the coupled vehicle-track solver at one output step (published by
# rail_beam_solver with method coupled). One rail's side: each wheel is one wheel of its wheelset.
std_msgs/Header header        # stamp: simulated time of this step
uint64 step                   # output step index (same as the AxleLoads step it answers)
string run_id                 # run this step belongs to (set by the source; see RunStatus)
string stage                  # flow-control stage of the producer
string instance               # producing instance (node + random id): tells restarted instances apart
string source                 # producing node and method, e.g. "rail_beam_solver_coupled/coupled"
float64[] position            # m, contact point of every wheel along the track (leading wheel first)
float64[] contact_force       # N, wheel-rail contact force per wheel, compression positive (0: no contact)
float64[] contact_deflection  # m, contact deflection per wheel, delta = z_wheel - w_rail - irregularity
float64[] irregularity        # m, track + wheel profile under each wheel, positive for a dip
string[] dof_names            # vehicle degrees of freedom, "body.bounce" / "body.pitch"
float64[] displacement        # m or rad per DOF, from the unloaded springs; downward / nose-down positive
float64[] acceleration        # m/s^2 or rad/s^2 per DOF, downward / nose-down positive
uint32[] loss_of_contact_count  # separations per wheel during this output step (contact force dropping to 0), counted at every coupled step
float64[] loss_of_contact_time  # s, time without contact per wheel during this output step (coupled steps with contact force 0)
float64[] contact_force_max   # N, largest contact force per wheel over the coupled steps of this output step
float64[] contact_force_min   # N, smallest contact force per wheel over those steps
