# The hyperparameters that trained the shipped models/rainbow-article.onnx: the Rainbow
# preset (config/algorithms/rainbow.yaml, where each choice is explained) plus
# three additions, each measured in docs/results/policy-history.md and its decision note:
# - a linear learning-rate decay (decision 0015). With a constant rate the
#   greedy policy swings from one checkpoint to the next (one run, seed 0: 126
#   to 295 of 300 selection episodes survived between episodes 100 and 200);
# - the greedy policy averaged over the updates (decision 0017): no averaged
#   checkpoint from episode 100 below 91 of 100, against 53 for the online net;
# - exploring starts (decision 0018): training episodes start with deficits up
#   to 70 instead of 40, so that near-empty stores are learnt; the energy
#   deaths of the policy shipped before went away.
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
# Discounted returns (gamma 0.95) lie in about [-15, 40]: +1 bonus a step at
# best (20 over the horizon), -10 on death, social rewards of 2-4.
distributional: { atoms: 51, v_min: -15.0, v_max: 40.0 }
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
