# Flow control: a stage reports the last output step it has fully processed and published.
std_msgs/Header header        # stamp: simulated time of that step
int64 step                    # last completed output step (-1: ready, nothing processed yet)
string node                   # fully qualified node name
string stage                  # "rail", "sleepers", "recorder", ...
