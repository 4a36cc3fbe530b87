# Training recipes: the Args fields (policies/<algo>.py) that `uavbridge train --mission M
# --algo A` sets before the command line's own options and --set, keyed mission -> algo.
# Each mcddpg entry is the recipe of the shipped policies/<mission>.pt (policies/README.md).
# Kept out of the mission YAML so that a recipe change leaves mission hashes alone.
s1:
  mcddpg: {minutes: 15, nstep: 5, beta_floor: 0.6}
s2:
  mcddpg: {minutes: 15, nstep: 5, beta_floor: 0.6}
s3:
  mcddpg: {minutes: 20, nstep: 5, beta_floor: 0.7}
s4:
  mcddpg: {minutes: 60, nstep: 5, beta_cap: 0.35}
s5:
  # seed 1: the shipped run, chosen among seeds 0-2 on the validation set (seed 8)
  mcddpg: {minutes: 60, seed: 1, nstep: 5, beta_cap: 0.35, actor_frame: body}
