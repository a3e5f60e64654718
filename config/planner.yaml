# The planner baseline (`mini-decision sim --baseline planner`): an upper
# bound that plans on the simulator itself (docs/decisions/0012-planner.md).
#
# At every step, each distinct action is scored on `rollouts` sampled futures
# of `horizon` steps: the action first, then `rollout_policy`, on a copy of
# the true environment whose world randomness is reseeded from the planner's
# own seeded stream. In the dark, sleep is also scored held for `hold` steps,
# on futures of `hold_horizon` steps. A move is taken instead of the rollout
# policy's own choice when it beats it by `min_advantage` on the same
# futures. Cost per step: up to rollouts x (10 x horizon + 2 x hold_horizon)
# simulated steps. `--planner-budget ROLLOUTS:HORIZON[:HOLD_HORIZON]`
# overrides them on the command line.

# Sampled futures per move (the same futures for every move).
rollouts: 4
# Steps per sampled future of an action taken once, its own step included.
horizon: 30
# Discount of the rollout return, in (0, 1]. The episode's return is not
# discounted, and a discount makes a death some hundred steps away (a lighted
# period outlasting the sleep left) look cheap.
discount: 1.0
# Value of being alive at a future's end, per step the episode still has
# (0..1000): what the rest of the episode would earn. A future that dies
# forfeits it, so death weighs what it costs in the true return, -10 and the
# rewards it forgoes, instead of -10 alone. The heuristic earns 0.345 a step
# (1026.76 over 2973.8 steps, docs/results/policy-history.md).
tail_reward_per_step: 0.35
# What acts after the candidate: heuristic, random or always:<action>.
rollout_policy: heuristic
# Besides each action once, an action that needs the dark (sleep) is also
# scored held for this many steps while it acts (0 or 1: none held)...
hold: 20
# ...on futures this long: a lighted period lasts up to 400 steps
# (config/sim.yaml), and a death from the sleep it leaves shows only if the
# future spans it.
hold_horizon: 450
# A move other than the rollout policy's own choice is taken only when it
# beats it by this much on average over the same sampled futures (one
# dominant bonus: smaller gains are mostly the noise of few futures); a held
# move must also die in fewer of them.
min_advantage: 1.0
# Steps each decision is held, every move scored held this long (1: the
# article's per-step decisions). `sim --baseline planner --hold-steps N`
# sets it to N, so that the planner under commitment plans for it.
commit: 1
