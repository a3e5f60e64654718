# PPO (Schulman et al. 2017): clipped surrogate, GAE, several epochs of
# minibatches, entropy bonus; actor and critic are separate MLPs.
# Table 5: lr 0.0003 (actor), critic lr 0.001, gamma 0.99, 1 hidden layer of
# 64, memory 100000 and target update 1 (neither applies to PPO), batch 32.
learning_rate: 3.0e-4
critic_learning_rate: 1.0e-3
adam_eps: 1.0e-5
# Table 5's 0.99 learns to survive more slowly in 100 episodes. Measured,
# seed 0, `train --algo ppo` (last 10 training episodes): gamma 0.99
# survived 2467 of 3000 steps on average, physiological 90.2; gamma 0.95
# all 3000, physiological 95.4.
gamma: 0.95
article_gamma: 0.99
gae_lambda: 0.95
hidden: [64]
# CleanRL's CartPole rollout is 4 envs x 128 steps; one env x 512 here.
rollout_steps: 512
epochs: 4
minibatch_size: 32
clip: 0.2
entropy_coef: 0.01
normalize_advantages: true
max_grad_norm: 0.5
