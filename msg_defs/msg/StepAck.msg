# Flow control: a stage reports the last output step it has fully processed and published.
std_msgs/Header header        # stamp: simulated time of that step
int64 step                    # last completed output step (-1: ready, nothing processed yet)
string node                   # fully qualified node name
string stage                  # "rail", "sleepers", "recorder", ...
uint32 messages_per_step      # data messages this node publishes for every step (so that a
                              #   recorder knows when it holds a step completely)
string[] topics               # the topics those messages go to
