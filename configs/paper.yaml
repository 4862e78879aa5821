# The paper's PPO table (DESIGN.md): learning rate decaying 1e-4 -> 1e-6, gamma 0.98, GAE 0.95, clip 0.2,
# entropy 0.05, 10 epochs, 1024 steps per update, ReLU [500, 300] for pi and vf, 256-dim features.
ppo:
  learning_rate: 1.0e-4
  learning_rate_end: 1.0e-6
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.05
  n_epochs: 10
  n_steps: 1024
  batch_size: 64
  net_arch: [500, 300]
  features_dim: 256
# The paper's reward parameters exactly: a minimum speed of 0 km/h (the package default is 15 km/h, since
# with 0 a car that stands still, centred, earns the full reward per step).
env:
  reward:
    min_speed_kmh: 0.0
# The package's reasoner and stop plans, as in the fast preset (the paper has no rule-based reasoner).
guidance:
  reasoner: v4
  stop_reference: true
