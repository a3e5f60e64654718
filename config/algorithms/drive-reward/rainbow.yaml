# The preset config/algorithms/rainbow.yaml for the comparison under the
# drive-reduction reward (docs/results.md, decision 0022), with one change:
# the categorical support. Under that reward a state's return is about its
# own drive D(s) = 100 * sum_i (d_i / 100)^2 (up to ~110 from the sweep's
# starting deficits, 100 and more near a death), minus the drive to come,
# -10 on death, social rewards of 2-4: [-20, 200], as in
# models/rainbow-train.yaml. The article reward's support would clip it.
# Rainbow (Hessel et al. 2018): double, dueling, distributional (C51),
# noisy nets, prioritized replay and 3-step returns.
# Table 5: lr 0.2, gamma 0.99, 4 hidden layers of 128, memory 100000, target
# model update 100 (a hard copy every 100 updates), batch 128, n-step 3.
# Table 5's lr 0.2 is about 3000x the usual Adam rate for Rainbow (6.25e-5):
# every weight would move by ~0.2 a step and the network diverges at once.
# We keep it here for the record and train at 5e-4.
learning_rate: 5.0e-4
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
