# Tuned for a laptop CPU (2 cores), so that ~50k steps show learning: fewer, larger minibatches per update
# (5 epochs of 256) and a higher learning rate (3e-4 -> 1e-5); a smaller initial action noise (std 0.30
# instead of 1.0: with std 0.6 the car weaves off the lane before it learns to steer) and no entropy bonus
# (it kept the noise up). results/README.md shows the curves behind each change.
ppo:
  learning_rate: 3.0e-4
  learning_rate_end: 1.0e-5
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  n_epochs: 5
  n_steps: 1024
  batch_size: 256
  net_arch: [500, 300]
  features_dim: 256
  log_std_init: -1.2
# The paper's min speed of 0 km/h makes the speed factor 1 at ANY speed below the target, so an agent
# that crawls at 2 km/h, centred, earns the full reward per step: in short CPU budgets PPO settles there.
# The fast preset uses the CARLA-SB3 reward_fn5 default of 15 km/h instead (speed factor v / 15 below it).
env:
  reward:
    min_speed_kmh: 15.0
