# The action Mini should perform, published on /mini/decision/action when the
# decided action changes (reliable, transient-local, depth 1: a behaviour layer
# that starts late still gets the current command).

# 0 is no action: a zeroed message commands nothing. The node publishes it
# when it stops commanding (deactivate, shutdown): the behaviour layer
# should then leave Mini idle.
uint8 ACTION_NONE=0
uint8 ACTION_SLEEP=1
uint8 ACTION_WAIT=2
uint8 ACTION_PLAY_WITH_USER=3
uint8 ACTION_PLAY_ALONE=4
uint8 ACTION_TALK=5
uint8 ACTION_MEDITATE=6
uint8 ACTION_REQUEST_AFFECT=7
uint8 ACTION_CALL_USER=8
uint8 ACTION_PLANNED_ACTIVITY=9
uint8 ACTION_TELL_REMINDER=10

std_msgs/Header header
# One of the ACTION_ constants.
uint8 action
# Its snake_case name, e.g. "play_with_user".
string action_name
# The decision tick that chose it (counts from the node's start, or from the
# restored state).
uint64 tick
# The policy's value of each action, in ACTION_ order from ACTION_SLEEP
# (element k is the value of the action numbered k + 1; empty when the
# heuristic fallback decided).
float32[] action_values
# Identifier of the policy file that decided (first 12 hex digits of its
# SHA-256), or "heuristic" for the fallback.
string policy_id
# True when the policy failed this tick and the heuristic decided instead.
bool fallback

# The agenda event the action serves, as received on the agenda topic, when
# the action is ACTION_PLANNED_ACTIVITY or ACTION_TELL_REMINDER (the event
# that was pending when it was decided). Empty, and kind 0, otherwise. A new
# event served by the same action is a new command.
string agenda_id
# AgendaEvent KIND_ and PRIORITY_ constants.
uint8 agenda_kind
uint8 agenda_priority
string agenda_text
