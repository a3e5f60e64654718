# The shipped recipe (models/rainbow-train.yaml) trained to commit (decision 0031):
# each decision held 6 steps (3 s); gamma and the schedules count decisions.
episodes: 110
reward: {drive: {exponent: 1.1, scale: 42}}
action_mask: true
action_repeat: 6
validation: {every: 5, from: 60, episodes: 30, seed: 500000}
learning_rate: 5.0e-4
learning_rate_decay: { end: 5.0e-5, updates: 50000 }
policy_average: 2.0e-4
initial_deficit_max: 70
article_learning_rate: 0.2
adam_eps: 1.5e-4
# 0.95 a step is 0.735 a 3 s decision: the same horizon.
gamma: 0.735
article_gamma: 0.99
hidden: [128, 128, 128, 128]
memory: 100000
batch_size: 128
target_update: {copy_every: 100}
n_step: 3
double: true
dueling: true
distributional: { atoms: 51, v_min: -20.0, v_max: 200.0 }
noisy: 0.1
prioritized: { alpha: 0.5, beta: { start: 0.4, end: 1.0, steps: 50000 }, eps: 1.0e-6 }
epsilon: { start: 1.0, end: 0.01, steps: 8000 }
learning_starts: 1000
train_every: 1
max_grad_norm: 10.0
loss: huber
