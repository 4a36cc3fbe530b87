# Training recipes: the Args fields (policies/<algo>.py) that `uavbridge train --mission M
# --algo A` sets before the command line's own options and --set, keyed mission -> algo.
# Each mcddpg entry is the recipe of the shipped policies/<mission>.pt (policies/README.md).
# Kept out of the mission YAML so that a recipe change leaves mission hashes alone.
# fidelity: env — the shipped policies were trained on the ideal step; `--fidelity real` on
# the command line trains in the realistic randomized world instead (policies/README.md:
# at these budgets it does not learn yet).
s1:
  mcddpg: {fidelity: env, minutes: 15, nstep: 5, beta_floor: 0.6}
s2:
  mcddpg: {fidelity: env, minutes: 15, nstep: 5, beta_floor: 0.6}
s3:
  mcddpg: {fidelity: env, minutes: 20, nstep: 5, beta_floor: 0.7}
s4:
  mcddpg: {fidelity: env, minutes: 60, nstep: 5, beta_cap: 0.35}
s5:
  # seed 1: the shipped run, chosen among seeds 0-2 on the validation set (seed 8)
  mcddpg: {fidelity: env, minutes: 60, seed: 1, nstep: 5, beta_cap: 0.35, actor_frame: body}
