# The best COVLM-RL with the paper's observation (no image) in this testbed (results/plans, part 4): the
# fast preset (reasoner v4, stop plans that ask the consistency loss for the brake) plus a stopped car in
# half of the training episodes (`random_stopped`; else a pedestrian stepping out or an oncoming turn).
# 3 seeds at 50k steps: SR 0.65 seen / 0.77 unseen on the v2 eval routes and 0.587 on the seen town's
# validation routes (the fast preset alone: 0.45 / 0.74 and 0.400), 11 of 60 stopped cars passed
# (0 without the mix). Not the default: it changes the training episodes, for every method.
extends: fast
env:
  scenario: random_stopped
