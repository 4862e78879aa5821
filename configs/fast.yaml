# Tuned for a laptop CPU (2 cores), so that ~50k steps show learning: fewer, larger minibatches per update
# (5 epochs of 256) and a higher learning rate (3e-4 -> 1e-5); a smaller initial action noise (std 0.30
# instead of 1.0: with std 0.6 the car weaves off the lane before it learns to steer) and no entropy bonus
# (it kept the noise up). results/README.md shows the curves behind each change.
# Four envs in subprocesses: the policy runs on a batch of 4 and the simulators on both cores. PPO
# training steps/s (`covlm bench --section train`): RL 31.8 -> 97.2, COVLM-RL 106.6 -> 164.3 (results §4.7).
run:
  n_envs: 4
ppo:
  learning_rate: 3.0e-4
  learning_rate_end: 1.0e-5
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  n_epochs: 5
  n_steps: 256  # x 4 envs: the same 1024-step rollout per update as one env of 1024
  batch_size: 256
  net_arch: [500, 300]
  features_dim: 256
  log_std_init: -1.2
  # No std schedule (ppo.log_std_end, log_std_decay_from): the deterministic-vs-sampled gap came from the
  # brake, fixed in the car (results §4.6); shrinking the std late left the policy stuck at standstill.
# COVLM-RL's consistency weight lambda (the paper gives no value; the code default is 0.1): at 0.1 the
# plans bound only one seed in three (agreement with the meta-action 0.20-0.78), at 1.0 all three
# (0.81-0.90), and training episodes succeeded 0.83-0.89 of the time from 20k to 40k steps against 0.24
# for seed 0 at 0.1 (results §4.9).
consistency:
  coef: 1.0
# The paper's min speed of 0 km/h makes the speed factor 1 at ANY speed below the target, so an agent
# that crawls at 2 km/h, centred, earns the full reward per step: in short CPU budgets PPO settles there.
# The fast preset uses the CARLA-SB3 reward_fn5 default of 15 km/h instead (speed factor v / 15 below it).
env:
  # RL / M-RL see the front view as class counts per 4 x 4 pixels (`seg_grid`) through a lean CNN: the
  # one-hot NatureCNN was ~75 % of their training time (results §4.7). COVLM-RL sees no image.
  seg_cell: 4
  reward:
    min_speed_kmh: 15.0
# The reasoner and its stop plans (results/plans, part 4, chosen on the seen town's validation routes by
# the rule written before the runs: 0.400 against v1's 0.353 over 3 seeds each): reasoner v4 (v2's
# turns, yielding and "stop" plans, plus the critical object's distance, closing speed and urgency in
# words), and a SLOW plan that says stop asks the consistency loss for the brake until the car stands.
guidance:
  reasoner: v4
  stop_reference: true
