# An event of the user's agenda (published on /mini/agenda). The node queues
# events and offers the next one to the model when none is pending.

uint8 KIND_ACTIVITY=1
uint8 KIND_REMINDER=2

uint8 PRIORITY_LOW=1
uint8 PRIORITY_MODERATE=2
uint8 PRIORITY_HIGH=3

std_msgs/Header header
# One of the KIND_ constants: an activity is done with planned_activity, a
# reminder with tell_reminder.
uint8 kind
# One of the PRIORITY_ constants.
uint8 priority
# The agenda's identifier for this event.
string id
# What the behaviour layer should say or do.
string text
