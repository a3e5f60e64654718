# Discrete Soft Actor-Critic (Christodoulou 2019): softmax actor, twin
# critics with Polyak-averaged targets, learned temperature.
# Table 5: lr 0.001 (actor), critic lr 0.01, gamma 0.99, 2 hidden layers of
# 20, memory 100000, target model update 1, batch 128.
learning_rate: 1.0e-3
# Table 5's critic rate 0.01 learns, then collapses. Measured, seed 0,
# `train --algo sac` (last 10 training episodes): 0.01 survived 1071 of 3000
# steps on average, physiological 86.4; 0.001 2686 steps, physiological 93.7.
critic_learning_rate: 1.0e-3
article_critic_learning_rate: 1.0e-2
alpha_learning_rate: 3.0e-4
initial_alpha: 1.0
# A fraction of log 10 = 2.30 nats. 0.89 (CleanRL) asks for a near-uniform
# policy over Mini's ten actions.
target_entropy_fraction: 0.5
adam_eps: 1.0e-8
gamma: 0.99
hidden: [20, 20]
memory: 100000
batch_size: 128
# Table 5's "1" as a Keras-RL target update is a copy after every update,
# that is, no target network; SAC's own convention is Polyak 0.005.
tau: 0.005
article_target_update: 1.0
learning_starts: 1000
train_every: 1
max_grad_norm: 10.0
