# The recipe of the shipped default, models/rainbow-committed.onnx: everything a
# run needs, so `mini-decision train --algo rainbow --hyper
# models/rainbow-committed-train.yaml --seed S --out DIR` is the whole run. It is
# the per-step recipe (models/rainbow-train.yaml, whose comments say why each
# setting) plus a switching cost (decision 0033): keeping the running behaviour
# earns 1.5 a step, so the policy leaves it only for an action better by that
# much, or once it ended for a reason of its own. Costs 0.2, 0.5, 1 and 2 gave
# 55, 35, 22 and 13 changes a minute (models/README.md).
episodes: 110
# Exponent 1.1: Eq. 7 weighs the deficits of the five ideal-100 processes
# about linearly while they are small, and a linear weight for sleep keeps the
# sleep deaths away; the 0.1 above it makes one large need cost more than
# several small ones, so the policy serves the large one first (the probe
# states of `policy inspect`). Exponent 2, and exponents 1.25 and 1.5, kept
# Mini less well (docs/results/policy-history.md, "What was tried on the way"). Scale 42 keeps the
# returns inside the support below.
reward: {drive: {exponent: 1.1, scale: 42}}
action_mask: true
validation: {every: 5, from: 60, episodes: 30, seed: 500000}
learning_rate: 5.0e-4
learning_rate_decay: { end: 5.0e-5, updates: 120000 }
policy_average: 2.0e-4
initial_deficit_max: 70
article_learning_rate: 0.2
adam_eps: 1.5e-4
# Table 5's 0.99 does not learn to survive in 100 episodes (see dqn.yaml).
# Measured for Rainbow, seed 0, 100 training episodes, then 100 evaluation
# episodes (`sim --policy`, seeds 0-99): gamma 0.9 (lr 2.5e-4) survived 83,
# 0.93 98, 0.95 95 (lr 2.5e-4) and 97 (lr 5e-4, this preset, with the most
# reward: 1207, the heuristic's 1027). models/README.md has the full card.
gamma: 0.95
article_gamma: 0.99
hidden: [128, 128, 128, 128]
memory: 100000
batch_size: 128
target_update: {copy_every: 100}
n_step: 3
double: true
dueling: true
# Under the drive reward a state's return is about its own drive D(s) (up to
# ~200 after an exploring start; D = 40 * sum d/100) minus the drive to come,
# -10 on death, social rewards of 2-4.
distributional: { atoms: 51, v_min: -20.0, v_max: 200.0 }
# sigma0 0.5 as in the paper is a lot of noise for 11 inputs; 0.1 is what
# small tasks use (Tianshou).
noisy: 0.1
prioritized: { alpha: 0.5, beta: { start: 0.4, end: 1.0, steps: 200000 }, eps: 1.0e-6 }
# The paper explores by the noise alone (epsilon 0). With a categorical head
# that noise barely moves the expected values once the return distributions
# are sharp, and exploration stalls (measured on the corridor test of
# tests/it/learn.rs: no goal reached in 4000 steps). As Tianshou's Rainbow does,
# an epsilon-greedy warm-up runs on top of the noise.
epsilon: { start: 1.0, end: 0.01, steps: 20000 }
learning_starts: 1000
train_every: 4
max_grad_norm: 10.0
loss: huber # unused: the categorical head uses the cross-entropy
switch_cost: 1.5
