# What Mini's behaviour layer said of a command, as the node credited it. The
# node publishes one on /mini/decision/behaviour for each answer it gets from
# the behaviour action (parameter behaviour_action), and its recordings keep
# them, so that replay credits the same behaviours. With these reports the
# model steps with the behaviour that ran, not with the one commanded.

# Accepted and executing: each step it runs in is credited with its effects.
uint8 STATUS_RUNNING=1
# Ended by itself (the goal SUCCEEDED): the next tick decides afresh.
uint8 STATUS_FINISHED=2
# Not accepted (or no answer): nothing of it ran; it is not asked for again
# for a while.
uint8 STATUS_REFUSED=3
# Started, then failed (the goal was ABORTED): as refused, from then on.
uint8 STATUS_ABORTED=4
# Stopped on the node's request (a new command preempted it, or the node
# stopped commanding).
uint8 STATUS_CANCELED=5

std_msgs/Header header
# The decision tick of the command (ActionCommand.tick).
uint64 tick
# The command's ActionCommand ACTION_ constant and its name.
uint8 action
string action_name
# One of the STATUS_ constants.
uint8 status
# The behaviour layer's reason or result message, when it gave one.
string message
