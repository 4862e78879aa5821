# The best COVLM-RL of this testbed (issue #14, item 8; results/README.md §5.3b): the fast preset, plus
#  - a critical-object scenario (cut-in, pedestrian stepping out, stopped car, ...) in every training
#    episode (`random_default`), so the policy meets them while it learns;
#  - for COVLM-RL only, the front segmentation view in the policy's input besides the meta-action and the
#    plan embedding. The paper's COVLM-RL gets no image; this preset leaves its observation on purpose.
# 3 seeds at 50k steps: SR 0.76 [0.67, 0.84] seen / 0.95 [0.91, 0.99] unseen on the v2 eval routes,
# 0.81 on the seen town's validation routes (main rows: 0.64 / 0.94 and 0.73), and 0.58 against 0.00
# past a stopped car. Agreement with the plan falls to 0.69-0.75 seen, 0.39-0.43 unseen.
extends: fast
env:
  scenario: random_default
methods:
  covlm:
    env:
      seg_camera: front
# the reasoner its policies trained with (the fast preset's v4 and stop plans came after them)
guidance:
  reasoner: v1
  stop_reference: false
