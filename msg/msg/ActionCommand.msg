# The action Mini should perform, published on /mini/decision/action when the
# decided action changes (reliable, transient-local, depth 1: a behaviour layer
# that starts late still gets the current command).

uint8 ACTION_SLEEP=0
uint8 ACTION_WAIT=1
uint8 ACTION_PLAY_WITH_USER=2
uint8 ACTION_PLAY_ALONE=3
uint8 ACTION_TALK=4
uint8 ACTION_MEDITATE=5
uint8 ACTION_REQUEST_AFFECT=6
uint8 ACTION_CALL_USER=7
uint8 ACTION_PLANNED_ACTIVITY=8
uint8 ACTION_TELL_REMINDER=9

std_msgs/Header header
# One of the ACTION_ constants.
uint8 action
# Its snake_case name, e.g. "play_with_user".
string action_name
# The decision tick that chose it (counts from the node's start, or from the
# restored state).
uint64 tick
# The policy's value of each action, in ACTION_ order (empty when the
# heuristic fallback decided).
float32[] action_values
# Identifier of the policy file that decided (first 12 hex digits of its
# SHA-256), or "heuristic" for the fallback.
string policy_id
# True when the policy failed this tick and the heuristic decided instead.
bool fallback
