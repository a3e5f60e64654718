# The planner baseline (`mini-decision sim --baseline planner`): an upper
# bound that plans on the simulator itself (docs/decisions/0012-planner.md).
#
# At every step, each distinct candidate action is scored by `rollouts`
# sampled futures of `horizon` steps: the candidate first, then
# `rollout_policy`, on a copy of the true environment whose world randomness
# is reseeded from the planner's own seeded stream. The action with the best
# mean discounted return is taken. Cost per step: up to 10 x rollouts x
# horizon simulated steps. `--planner-budget ROLLOUTS:HORIZON` overrides the
# first two on the command line.

# Sampled futures per candidate action (the same futures for every candidate).
rollouts: 4
# Steps per sampled future, the candidate's own step included.
horizon: 400
# Discount of the rollout return, in (0, 1]. The episode's return is not
# discounted, and a discount makes a death some hundred steps away (a lighted
# period outlasting the sleep left) look cheap.
discount: 1.0
# Value of being alive at a future's end, per step the episode still has
# (0..1000): what the rest of the episode would earn. A future that dies
# forfeits it, so death weighs what it costs in the true return, -10 and the
# rewards it forgoes, instead of -10 alone. The heuristic earns 0.345 a step
# (1026.76 over 2973.8 steps, models/README.md).
tail_reward_per_step: 0.35
# What acts after the candidate: heuristic, random or always:<action>.
rollout_policy: heuristic
# Besides each action once, an action that needs the dark (sleep) is also
# scored held for this many steps while it acts (0 or 1: none held).
hold: 20
# A move other than the rollout policy's own choice is taken only when it
# beats it by this much on average over the same sampled futures.
min_advantage: 0.5
