# The decision loop's state, published on /mini/decision/state every tick.
# Arrays of seven follow the PROCESS_ order.

uint8 PROCESS_SLEEP=0
uint8 PROCESS_SOCIAL_ENTERTAINMENT=1
uint8 PROCESS_SELF_ENTERTAINMENT=2
uint8 PROCESS_COGNITIVE_INTERACTION=3
uint8 PROCESS_PHYSICAL_INTERACTION=4
uint8 PROCESS_STRESS=5
uint8 PROCESS_ENERGY=6

std_msgs/Header header
uint64 tick

# The biological processes' current values (0..100), their deficits and the
# motivations they give rise to.
float64[7] processes
float64[7] deficits
float64[7] motivations
# PROCESS_ constant of the most intense motivation.
uint8 dominant_motivation

# Stimuli, 0..100: light intensity and user intensity.
float64 light
float64 user

# The pending agenda event (AgendaEvent KIND_/PRIORITY_ constants, 0 when
# none) and how many more wait in the queue.
uint8 agenda_kind
uint8 agenda_priority
uint32 agenda_queued

# Physiological well-being of this tick (0..100), the social reward it earned
# and the social well-being since the node started (0..100).
float64 physiological_wellbeing
float64 social_reward
float64 social_wellbeing

# The action decided this tick (ActionCommand ACTION_ constants) and who
# decided it.
uint8 action
string action_name
string policy_id
bool fallback

# Shadow policy (empty id when none): what it would have done and how often it
# has agreed with the active policy.
string shadow_policy_id
uint8 shadow_action
float64 shadow_agreement

# Input health: streams silent past their timeout, and counters since start.
bool face_stale
bool light_stale
uint64 ticks_skipped
uint64 policy_faults
uint64 inputs_rejected
