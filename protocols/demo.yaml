# A short variant of the paper's protocol for demos, tests and rehearsals: 4 comparisons of
# 5 s / 2 s / 5 s on a batch of 12 runs in real time in about a minute and a half, and in
# well under a second on the virtual clock (--fast). Keys not given take the paper's values
# (see `prefex protocol show protocols/demo.yaml`).
format_version: 1
name: demo
description: Short demo protocol (4 comparisons, 5 s trials, batch of 12).

batch:
  size: 12                   # distinct random profiles

comparisons: 4               # pairwise comparisons

timing:
  trial_s: 5.0               # seconds with A, and again with B
  gap_s: 2.0                 # seconds off between them
  answer_s: 2.0              # seconds unassisted while the answer is taken

familiarization:
  duration_s: 20.0           # a short familiarization walk

validation:
  groups: [peak_torques, peak_times, rise_times]
  repeats: 1

learning:
  acquisition: auto
  beta: infer
  prior_samples: 20000
